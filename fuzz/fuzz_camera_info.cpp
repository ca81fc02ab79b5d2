// A ROS camera_info YAML file (one camera of a calibration), and the pair check on top of it.
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/perception/stereo_calibration.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vfix::fuzz::as_file(data, size, "left.yaml");
  try {
    vfix::perception::load_ros_stereo(path, path);
  } catch (const std::exception&) {
  }
  return 0;
}
