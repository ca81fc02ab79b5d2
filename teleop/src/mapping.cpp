#include "vfix/teleop/mapping.hpp"

#include <stdexcept>

namespace vfix::teleop {

namespace {

// Master axes in the camera's optical frame: x (towards the operator) -> -z, y (right) -> +x,
// z (up) -> -y.
Eigen::Matrix3d camera_from_master() {
  Eigen::Matrix3d R;
  R << 0, 1, 0,  //
      0, 0, -1,  //
      -1, 0, 0;
  return R;
}

}  // namespace

MasterSlaveMapping::MasterSlaveMapping(const MappingConfig& config, const Eigen::Vector3d& p_master_start,
                                       const Eigen::Vector3d& p_tool_start, const Eigen::Matrix3d& R_base_camera)
    : config_(config),
      R_base_master_(R_base_camera * camera_from_master()),
      p_master_ref_(p_master_start),
      p_tool_ref_(p_tool_start) {
  if (!(config.position_scale > 0) || !p_master_start.allFinite() || !p_tool_start.allFinite() ||
      !R_base_camera.allFinite() || std::abs(R_base_camera.determinant() - 1.0) > 1e-6 ||
      ((config.workspace_hi_base_m - config.workspace_lo_base_m).array() <= 0).any()) {
    throw std::invalid_argument(
        "MasterSlaveMapping: scale > 0, finite start poses, a rotation, and a non-empty workspace");
  }
}

Eigen::Vector3d MasterSlaveMapping::tool_position(const Eigen::Vector3d& p_master) const noexcept {
  if (clutched_ || !p_master.allFinite()) return held_tool_;
  const Eigen::Vector3d p = p_tool_ref_ + config_.position_scale * (R_base_master_ * (p_master - p_master_ref_));
  return p.cwiseMax(config_.workspace_lo_base_m).cwiseMin(config_.workspace_hi_base_m);
}

void MasterSlaveMapping::set_clutch(bool pressed, const Eigen::Vector3d& p_master) noexcept {
  if (pressed == clutched_ || !p_master.allFinite()) return;
  if (pressed) {
    held_tool_ = tool_position(p_master);
  } else {
    // Continue from the held tool position with the master where it is now.
    p_tool_ref_ = held_tool_;
    p_master_ref_ = p_master;
  }
  clutched_ = pressed;
}

}  // namespace vfix::teleop
