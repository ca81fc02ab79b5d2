#pragma once
// A slave arm without dynamics, for the loop's tests and benchmark: no MuJoCo, no rendering.

#include <Eigen/Geometry>

#include "vfix/devices/slave_robot.hpp"

namespace vfix::sim {

/// A stand-in for tests of the loop: the tool moves to the commanded pose with a first-order lag
/// (time constant tau), feels no contact, and can be made to stop answering.
class KinematicSlave final : public devices::SlaveRobot {
 public:
  explicit KinematicSlave(double tau_s = 0.02) : tau_s_(tau_s) {}
  devices::SlaveState read() noexcept override {
    devices::SlaveState s;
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

}  // namespace vfix::sim
