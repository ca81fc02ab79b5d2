#pragma once
// The Force Dimension Omega 7 through the vendor SDK (libdhd), loaded at run time with dlopen so
// that vfix builds and runs without it (the SDK's headers are proprietary and not used: the few
// functions are declared here from their documented signatures).
//
// A haptic thread owns the device: at haptic_rate it reads position, velocity and gripper angle
// and writes the latest force from the control loop; read() and command_force() only touch
// wait-free mailboxes. The force sent is always finite, saturated at max_force, zero when the
// loop's force is older than command_timeout, zero on any SDK error, and zero when the device is
// closed, when the process exits, and on SIGINT, SIGTERM, SIGHUP, SIGQUIT and fatal signals
// (the handler zeroes every open device, then passes the signal on).
//
// Return codes: negative is an error (counted; the force goes to zero and read() turns invalid
// after error_limit in a row), 1 (timeguard) and 2 (motor saturated) are warnings (counted).
// Frames: the SDK's device frame (x towards the operator, y right, z up), metres and newtons.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>

#include "vfix/devices/haptic_device.hpp"

namespace vfix::drivers {

struct ForceDimensionConfig {
  std::string library = "libdhd.so";  ///< dlopen name or path.
  int device_id = -1;                 ///< -1: the first device (dhdOpen); else dhdOpenID.
  double max_force_N = 12.0;          ///< dhdSetMaxForce; the Omega 7 gives 12 N continuous.
  double haptic_rate_hz = 2000.0;     ///< The haptic thread's rate.
  double command_timeout_s = 0.01;    ///< The loop's force older than this: zero.
  int error_limit = 10;               ///< Errors in a row before read() reports the device lost.
  /// Gripper angle [rad] mapped to closure 0 (open) .. 1 (closed); the Omega 7 opens about 30 deg.
  double gripper_open_rad = 0.5, gripper_closed_rad = 0.05;
  /// dhdSetWatchdog's value (0: off). The SDK's watchdog zeroes the forces by itself when no
  /// command arrives within it; Force Dimension document its unit as 125 us (re-check per SDK).
  int watchdog = 80;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct ForceDimensionStats {
  double com_freq_khz = 0;         ///< dhdGetComFreq: the SDK's refresh rate [kHz].
  std::uint64_t cycles = 0;        ///< Haptic thread iterations.
  std::uint64_t errors = 0;        ///< Negative returns.
  std::uint64_t timeguard = 0;     ///< Warning 1.
  std::uint64_t saturated = 0;     ///< Warning 2.
  std::uint64_t stale_forces = 0;  ///< Iterations that sent zero because the loop's force was stale.
  bool realtime = false;           ///< The haptic thread got SCHED_FIFO (priority 75).
};

class ForceDimensionMaster final : public devices::HapticDevice {
 public:
  /// Loads the SDK, opens the device, enables forces and starts the haptic thread. Throws
  /// std::runtime_error naming the library (not found, or a missing function) or the SDK call
  /// and its return code.
  explicit ForceDimensionMaster(const ForceDimensionConfig& config);
  /// Zero force, forces disabled, device closed.
  ~ForceDimensionMaster() override;

  devices::HapticState read() noexcept override;
  void command_force(const Eigen::Vector3d& F_N) noexcept override;

  ForceDimensionStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::drivers
