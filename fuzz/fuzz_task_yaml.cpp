// A task file, as both of its readers take it: the fixtures (constraints) and the detector
// (perception). Each returns a configuration or throws a std::exception naming the problem.
#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

#include "vfix/constraints/task_config.hpp"
#include "vfix/perception/detector_config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    vfix::constraints::parse_task_config(text, "task.yaml");
  } catch (const std::exception&) {
  }
  try {
    vfix::perception::parse_detector_config(text, "task.yaml");
  } catch (const std::exception&) {
  }
  return 0;
}
