#include "vfix/teleop/transparency.hpp"

#include <stdexcept>

namespace vfix::teleop {

BilateralScheme parse_bilateral_scheme(const std::string& name) {
  if (name == "position-force") return BilateralScheme::kPositionForce;
  if (name == "position-position") return BilateralScheme::kPositionPosition;
  throw std::invalid_argument("bilateral scheme '" + name + "': expected position-force or position-position");
}

const char* to_string(BilateralScheme scheme) {
  return scheme == BilateralScheme::kPositionForce ? "position-force" : "position-position";
}

TransparencyLayer::TransparencyLayer(const TransparencyConfig& config, const MasterSlaveMapping& mapping,
                                     const Eigen::Matrix3d& R_base_tool, double position_scale)
    : config_(config), mapping_(mapping), R_base_tool_(R_base_tool), scale_(position_scale) {
  if (!(position_scale > 0) || !(config.force_scale >= 0) || !(config.position_stiffness_N_m >= 0) ||
      !(config.position_damping_Ns_m >= 0) || !(config.master_damping_Ns_m >= 0)) {
    throw std::invalid_argument("TransparencyLayer: scale > 0 and non-negative gains");
  }
}

LoopCommand TransparencyLayer::operator()(const LoopState& s, double) noexcept {
  LoopCommand cmd;
  cmd.T_base_tool_desired.linear() = R_base_tool_;
  cmd.T_base_tool_desired.translation() = mapping_.tool_position(s.master.p_master_handle_m);
  if (config_.scheme == BilateralScheme::kPositionForce) {
    F_fb_ = config_.force_scale * mapping_.to_master(s.slave.F_ext_base_N);
  } else {
    const Eigen::Vector3d lag_base = s.slave.T_base_tool.translation() - cmd.T_base_tool_desired.translation();
    F_fb_ = config_.position_stiffness_N_m * mapping_.to_master(lag_base) / scale_ -
            config_.position_damping_Ns_m * s.master.v_master_handle_m_s;
  }
  F_vf_ = mapping_.to_master(s.F_vf_base_N);
  cmd.F_master_N = F_fb_ + F_vf_;
  cmd.F_master_damping_N = -config_.master_damping_Ns_m * s.master.v_master_handle_m_s;
  return cmd;
}

}  // namespace vfix::teleop
