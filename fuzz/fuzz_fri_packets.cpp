// FRI 1.0 datagrams as the KRC (measurement) and the remote side (command) send them: decoded
// only when size and header agree, and every field read without undefined behaviour.
#include <Eigen/Geometry>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "vfix/drivers/fri/packets.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vfix::drivers::fri;
  if (const auto m = decode_measurement(data, size)) {
    Eigen::Matrix<double, 3, 4> pose;
    for (int i = 0; i < 12; ++i) pose(i / 4, i % 4) = m->data.msr_cart_pos[i];
    volatile bool finite = pose.allFinite();
    (void)finite;
    volatile int quality = static_cast<int>(m->interface.quality);
    (void)quality;
  }
  if (const auto c = decode_command(data, size)) {
    volatile float s = c->command.cart_stiffness[0];
    (void)s;
  }
  return 0;
}
