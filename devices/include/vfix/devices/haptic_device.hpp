#pragma once
// The haptic master as the control loop sees it (real: the Force Dimension SDK; simulated: sim's SimHapticMaster).
// Master frame: the device's own base frame, metres; forces in newtons in that frame.

#include <Eigen/Core>

namespace vfix::devices {

struct HapticState {
  double stamp_s = 0;                                             ///< When the state was sampled [s].
  Eigen::Vector3d p_master_handle_m = Eigen::Vector3d::Zero();    ///< Handle position [m].
  Eigen::Vector3d v_master_handle_m_s = Eigen::Vector3d::Zero();  ///< Handle velocity [m/s].
  double gripper_closure = 0;                                     ///< 0 open .. 1 closed.
  bool valid = false;                                             ///< False when the device did not answer.
};

/// Called from the 1 kHz loop: both calls must be real-time safe (no allocation, no blocking).
class HapticDevice {
 public:
  virtual ~HapticDevice() = default;
  virtual HapticState read() noexcept = 0;
  /// The force on the handle [N]; implementations saturate it at the device's limit and apply
  /// zero for non-finite input.
  virtual void command_force(const Eigen::Vector3d& F_N) noexcept = 0;
};

}  // namespace vfix::devices
