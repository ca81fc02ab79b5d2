// live.yaml, the live session's configuration (read, checked key by key; no device is opened).
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/live/live_session.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vfix::fuzz::as_file(data, size, "live.yaml");
  try {
    vfix::live::load_live_config(path);
  } catch (const std::exception&) {
  }
  return 0;
}
