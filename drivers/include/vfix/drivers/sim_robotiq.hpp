#pragma once
// The protocol peer of RobotiqGripper: a simulated Robotiq 2F-85 behind a Modbus TCP server.
#include <cstdint>
#include <memory>

#include "vfix/drivers/peer_fault.hpp"
#include "vfix/drivers/robotiq.hpp"

namespace vfix::drivers {

/// A simulated 2F-85 behind a Modbus TCP server on 127.0.0.1 (any free port): activation takes
/// 0.1 s, the fingers travel at the commanded speed (full stroke in 0.5 s at full speed), and a
/// part placed between them stops a closing motion with gOBJ = 2.
class SimRobotiq {
 public:
  /// Listens on 127.0.0.1:port (0: any free port); throws std::runtime_error naming the port.
  explicit SimRobotiq(int port = 0);
  ~SimRobotiq();
  int port() const noexcept;
  /// A part that stops the fingers at this closure (0..1); negative: nothing between them.
  void place_object(double at_closure);
  double closure() const;
  bool activated() const;
  /// Stops answering (the connection stays open, requests time out).
  void set_silent(bool silent);
  /// kClosed drops the connection and stops listening; the fault's end listens again on the port.
  void set_fault(PeerFault fault);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
