// parts.csv, the detector's output that `vfix force` reads.
#include <cstddef>
#include <cstdint>
#include <exception>

#include "common.hpp"
#include "vfix/constraints/parts_csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = vfix::fuzz::as_file(data, size, "parts.csv");
  try {
    vfix::constraints::read_last_parts(path);
  } catch (const std::exception&) {
  }
  return 0;
}
