// The ATI Net F/T's RDT records and requests (big-endian): decoded only at their exact sizes, and
// a decoded record encodes back to the same bytes.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "vfix/drivers/netft.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vfix::drivers::rdt;
  Record r;
  if (decode(data, size, &r)) {
    unsigned char again[kRecordSize];
    encode(r, again);
    if (std::memcmp(again, data, kRecordSize) != 0) std::abort();  // the codec must round-trip
  }
  Request q;
  if (decode(data, size, &q)) {
    unsigned char again[kRequestSize];
    encode(q, again);
  }
  return 0;
}
