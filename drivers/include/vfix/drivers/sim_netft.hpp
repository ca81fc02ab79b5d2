#pragma once
// The protocol peer of NetFtSensor: a simulated ATI Net F/T speaking RDT on the loopback interface.
#include <cstdint>
#include <memory>

#include "vfix/drivers/netft.hpp"
#include "vfix/drivers/peer_fault.hpp"

namespace vfix::drivers {

/// A simulated Net F/T on 127.0.0.1 for tests and dry runs: answers RDT requests from whoever
/// sends them, streams records at rate_hz while started, applies set-bias, and drops records
/// or falls silent on demand.
class SimNetFt {
 public:
  /// Binds 127.0.0.1:port (0: any free port); throws std::runtime_error naming the port.
  explicit SimNetFt(double rate_hz = 1000.0, double counts_per_force = 1e6, double counts_per_torque = 1e6,
                    std::uint16_t port = 0);
  ~SimNetFt();
  std::uint16_t port() const noexcept;
  /// The wrench the sensor feels, sensor frame.
  void set_wrench(const Eigen::Vector3d& force_N, const Eigen::Vector3d& torque_Nm);
  void set_drop_probability(double p);
  void set_silent(bool silent);
  /// kClosed frees the port and binds it again when the fault ends.
  void set_fault(PeerFault fault);
  void set_status(std::uint32_t status);
  bool streaming() const;
  std::uint64_t records_sent() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
