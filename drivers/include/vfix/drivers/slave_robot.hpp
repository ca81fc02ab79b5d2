#pragma once
// The slave arm as the control loop sees it (real: KUKA FRI in Cartesian impedance mode;
// simulated: MuJoCo, or the kinematic stand-in below). Base frame: REP 103, metres, newtons.

#include <Eigen/Geometry>

namespace vfix::drivers {

struct SlaveState {
  double stamp_s = 0;                                    ///< When sampled [s].
  Eigen::Isometry3d T_base_tool = Eigen::Isometry3d::Identity();  ///< Measured tool pose.
  Eigen::Vector3d F_ext_base_N = Eigen::Vector3d::Zero();         ///< Filtered wrist force.
  /// The gripper reports an object between its fingers (Robotiq 2F-85: gOBJ, closure stopped by
  /// an object); false for a gripper that cannot tell.
  bool gripper_holds_object = false;
  bool valid = false;                                    ///< False when the arm did not answer.
};

/// Both calls are real-time safe.
class SlaveRobot {
 public:
  virtual ~SlaveRobot() = default;
  virtual SlaveState read() noexcept = 0;
  /// The desired tool pose for the arm's Cartesian impedance controller.
  virtual void command(const Eigen::Isometry3d& T_base_tool_desired) noexcept = 0;
};

/// A stand-in for tests of the loop: the tool moves to the commanded pose with a first-order lag
/// (time constant tau), feels no contact, and can be made to stop answering.
class KinematicSlave final : public SlaveRobot {
 public:
  explicit KinematicSlave(double tau_s = 0.02) : tau_s_(tau_s) {}
  SlaveState read() noexcept override {
    SlaveState s;
    s.stamp_s = stamp_s_;
    s.T_base_tool = T_;
    s.valid = answering_;
    return s;
  }
  void command(const Eigen::Isometry3d& T_desired) noexcept override {
    if (T_desired.matrix().allFinite()) target_ = T_desired;
  }
  void step(double dt_s) noexcept {
    if (!answering_) return;  // a silent arm: its state no longer advances
    const double a = dt_s / (tau_s_ + dt_s);
    T_.translation() += a * (target_.translation() - T_.translation());
    T_.linear() = target_.linear();
    stamp_s_ += dt_s;
  }
  void set_answering(bool answering) noexcept { answering_ = answering; }
  void place(const Eigen::Isometry3d& T) noexcept { T_ = target_ = T; }

 private:
  double tau_s_;
  double stamp_s_ = 0;
  bool answering_ = true;
  Eigen::Isometry3d T_ = Eigen::Isometry3d::Identity(), target_ = Eigen::Isometry3d::Identity();
};

}  // namespace vfix::drivers
