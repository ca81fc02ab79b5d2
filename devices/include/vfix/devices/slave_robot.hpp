#pragma once
// The slave arm as the control loop sees it (real: KUKA FRI in Cartesian impedance mode;
// simulated: MuJoCo, or sim's kinematic stand-in). Base frame: REP 103, metres, newtons.

#include <Eigen/Geometry>

namespace vfix::devices {

struct SlaveState {
  double stamp_s = 0;                                             ///< When sampled [s].
  Eigen::Isometry3d T_base_tool = Eigen::Isometry3d::Identity();  ///< Measured tool pose.
  Eigen::Vector3d F_ext_base_N = Eigen::Vector3d::Zero();         ///< Filtered wrist force.
  /// The gripper reports an object between its fingers (Robotiq 2F-85: gOBJ, closure stopped by
  /// an object); false for a gripper that cannot tell.
  bool gripper_holds_object = false;
  bool valid = false;  ///< False when the arm did not answer.
  /// The arm follows the commanded pose (FRI: command mode); false while it holds still under its
  /// own controller (FRI monitor mode, after a bad link), when the loop must not act on it.
  bool following = true;
};

/// Both calls are real-time safe.
class SlaveRobot {
 public:
  virtual ~SlaveRobot() = default;
  virtual SlaveState read() noexcept = 0;
  /// The desired tool pose for the arm's Cartesian impedance controller.
  virtual void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept = 0;
};

}  // namespace vfix::devices
