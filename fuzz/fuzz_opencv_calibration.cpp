// vfix's check of OpenCV stereo_calib files (intrinsics.yml, extrinsics.yml) before cv::FileStorage
// reads them. FileStorage's own parser hangs on some hostile files that pass it
// (fuzz/known_limits/opencv/, docs/fuzzing.md): what it does is its own. The input is split at its
// first NUL: intrinsics, then extrinsics.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/perception/stereo_calibration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::uint8_t* split = std::find(data, data + size, 0);
  const std::string intrinsics = vfix::fuzz::as_file(data, static_cast<std::size_t>(split - data), "intrinsics.yml");
  const std::size_t rest = split == data + size ? 0 : static_cast<std::size_t>(data + size - split - 1);
  const std::string extrinsics = vfix::fuzz::as_file(split == data + size ? split : split + 1, rest, "extrinsics.yml");
  try {
    vfix::perception::check_opencv_calibration_file(intrinsics);
    vfix::perception::check_opencv_calibration_file(extrinsics);
  } catch (const std::exception&) {
  }
  return 0;
}
