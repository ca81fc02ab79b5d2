// vfix's check of a ROS 1 bag's structure before librosbag reads it (lengths, header fields,
// counts, chunk sizes, index offsets: ros/src/bag_check.cpp). librosbag itself is not fuzzed here:
// what it does with a bag that passes the check is its own (docs/fuzzing.md, known limits: the
// contents of bz2 and lz4 chunks).
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/ros/stereo_bag.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vfix::fuzz::as_file(data, size, "input.bag");
  try {
    vfix::ros_bridge::check_bag_file(path);
  } catch (const std::exception&) {
  }
  return 0;
}
