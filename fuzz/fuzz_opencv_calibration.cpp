// OpenCV's stereo_calib files (intrinsics.yml with extrinsics.yml), read through cv::FileStorage
// and checked by vfix after it. The input is split at its first NUL: intrinsics, then extrinsics.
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
    vfix::perception::load_opencv_stereo(intrinsics, extrinsics);
  } catch (const std::exception&) {
  }
  return 0;
}
