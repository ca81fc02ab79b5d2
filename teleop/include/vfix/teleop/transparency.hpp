#pragma once
// The transparency layer of the two-layer approach: from the master and slave states to the
// slave's set-point and the force the operator should feel, u = F_fb + F_vf (the operator adds
// F_h). The passivity layer (EnergyTank, in Session and SlaveSide) then decides how much of it
// is applied. A Session controller: pure computation, real-time safe.
//
// Schemes:
// - position-force (default): F_fb = force_scale * F_ext, the filtered wrist force, felt in the
//   master frame (the environment's force on the tool, in the direction it acts);
// - position-position: F_fb = K (x_slave - x_desired) / scale - B v_master in the master frame: the
//   master is pulled towards where the slave is.
// Both add a damper on the handle, -B_master v_master, returned as the command's dissipative force.
// F_vf is the session's guidance at the slave tool, turned into the master frame.

#include <Eigen/Geometry>
#include <string>

#include "vfix/teleop/mapping.hpp"
#include "vfix/teleop/session.hpp"

namespace vfix::teleop {

enum class BilateralScheme { kPositionForce, kPositionPosition };
/// "position-force" or "position-position"; throws std::invalid_argument otherwise.
BilateralScheme parse_bilateral_scheme(const std::string& name);
const char* to_string(BilateralScheme scheme);

struct TransparencyConfig {
  BilateralScheme scheme = BilateralScheme::kPositionForce;
  double force_scale = 1.0;               ///< Position-force: master force per wrist force.
  double position_stiffness_N_m = 150.0;  ///< Position-position coupling at the master.
  double position_damping_Ns_m = 2.0;
  /// Both schemes: damping on the master handle (dissipative: its energy fills the master tank).
  /// It steadies the hand against the reflected inertia of the gripper.
  double master_damping_Ns_m = 5.0;
};

class TransparencyLayer {
 public:
  /// The slave keeps the orientation R_base_tool (the task is position-only).
  TransparencyLayer(const TransparencyConfig& config, const MasterSlaveMapping& mapping,
                    const Eigen::Matrix3d& R_base_tool, double position_scale);

  LoopCommand operator()(const LoopState& state, double dt_s) noexcept;

  /// The last cycle's terms, master frame [N] (for the log).
  const Eigen::Vector3d& feedback_master_N() const noexcept { return F_fb_; }
  const Eigen::Vector3d& guidance_master_N() const noexcept { return F_vf_; }

 private:
  TransparencyConfig config_;
  const MasterSlaveMapping& mapping_;
  Eigen::Matrix3d R_base_tool_;
  double scale_;
  Eigen::Vector3d F_fb_ = Eigen::Vector3d::Zero(), F_vf_ = Eigen::Vector3d::Zero();
};

}  // namespace vfix::teleop
