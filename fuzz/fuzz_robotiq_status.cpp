// The Robotiq 2F-85's three input registers: any 48 bits decode to a status in range.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "vfix/drivers/robotiq.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 6) return 0;
  std::uint16_t registers[3];
  std::memcpy(registers, data, sizeof registers);
  const vfix::drivers::robotiq::Status s = vfix::drivers::robotiq::decode_status(registers);
  if (!(s.position >= 0 && s.position <= 255)) std::abort();
  return 0;
}
