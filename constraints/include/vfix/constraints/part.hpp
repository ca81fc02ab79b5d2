#pragma once
// What perception reports: parts in the robot base frame (REP 103: x forward, y left, z up).

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::constraints {

struct Part {
  int track_id = -1;                                 ///< Stable over frames; unique within a PartSet.
  std::string class_name;                            ///< A class of the task file, e.g. "bolt" or "fixture".
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();  ///< Reference point [m]: a bolt's top centre, the fixture's hole.
  std::optional<Eigen::Isometry3d> T_base_part;      ///< 6-DoF pose, when CAD matching gave one.
  std::shared_ptr<const TriangleMesh> mesh;          ///< CAD model in the part frame; needs T_base_part.
};

struct PartSet {
  double stamp_s = 0.0;  ///< Capture time of the images the parts come from [s].
  std::vector<Part> parts;
  /// The table the parts stand on, n . x + d = 0 with n up (base frame); zero: not known.
  Eigen::Vector4d table_plane_base = Eigen::Vector4d::Zero();
};

}  // namespace vfix::constraints
