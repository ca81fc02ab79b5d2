#pragma once
// From the master handle to the slave tool, as the operator sees the scene through the camera.
//
// Master frame (Force Dimension convention): x towards the operator, y to the operator's right,
// z up. The mapping expresses master motion in the camera's view: handle right -> tool right in
// the image (camera +x), handle up -> up in the image (camera -y), handle towards the operator ->
// towards the camera (camera -z). Positions are scaled and offset by the poses recorded at the
// start (generic initial poses); a clutch re-centres the master without moving the slave; the
// tool is kept inside a workspace box of the base frame.

#include <Eigen/Geometry>

namespace vfix::teleop {

struct MappingConfig {
  double position_scale = 2.0;  ///< Tool displacement per master displacement.
  Eigen::Vector3d workspace_lo_base_m = Eigen::Vector3d(0.25, -0.35, -0.10);
  Eigen::Vector3d workspace_hi_base_m = Eigen::Vector3d(0.85, 0.35, 0.50);
};

class MasterSlaveMapping {
 public:
  /// R_base_camera: orientation of the camera's optical frame in the base frame (eye-in-hand:
  /// taken at start and kept, so the mapping does not turn while the arm moves).
  MasterSlaveMapping(const MappingConfig& config, const Eigen::Vector3d& p_master_start_m,
                     const Eigen::Vector3d& p_tool_start_base_m, const Eigen::Matrix3d& R_base_camera);

  /// The desired tool position for a master position; while clutched, the tool holds.
  Eigen::Vector3d tool_position(const Eigen::Vector3d& p_master_m) const noexcept;
  /// Clutch pressed (true) / released (false) at master position p: on release, the master's
  /// motion while clutched is absorbed, so the tool continues from where it held.
  void set_clutch(bool pressed, const Eigen::Vector3d& p_master_m) noexcept;
  bool clutched() const noexcept { return clutched_; }

  /// A base-frame force [N] felt at the master (the transpose of the motion map, without the
  /// position scale: forces are scaled by the bilateral scheme).
  Eigen::Vector3d to_master(const Eigen::Vector3d& F_base_N) const noexcept {
    return R_base_master_.transpose() * F_base_N;
  }
  /// A master-frame vector in the base frame (rotation only).
  Eigen::Vector3d to_base(const Eigen::Vector3d& v_master) const noexcept { return R_base_master_ * v_master; }

 private:
  MappingConfig config_;
  Eigen::Matrix3d R_base_master_;
  Eigen::Vector3d p_master_ref_, p_tool_ref_;
  bool clutched_ = false;
  Eigen::Vector3d held_tool_ = Eigen::Vector3d::Zero();
};

}  // namespace vfix::teleop
