#pragma once
// Registering a CAD model to the points of a part, for a 6-DoF pose (and a mesh fixture).

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <vector>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::perception {

struct CadMatchConfig {
  double voxel_m = 0.003;             ///< Both clouds are voxelized at this size first.
  double normal_radius_m = 0.0075;    ///< ~2.5 voxels
  double feature_radius_m = 0.015;    ///< FPFH support, ~5 voxels
  int ransac_iterations = 20000;      ///< SampleConsensusPrerejective
  int correspondence_randomness = 5;  ///< nearest features drawn from per sample
  double similarity = 0.9;            ///< polygonal edge-length similarity of a hypothesis
  double inlier_fraction = 0.25;      ///< of the model, for a global hypothesis to count
  double icp_max_distance_m = 0.006;  ///< ICP correspondences, ~2 voxels
  int icp_iterations = 50;
  /// With a guess: keep the guess's z axis and height, refine only x, y and the turn about z (an
  /// upright part on a table; a partial view would otherwise tilt a 6-DoF fit).
  bool upright = false;
};

struct CadMatch {
  Eigen::Isometry3d T_scene_model = Eigen::Isometry3d::Identity();
  double rmse_m = 0;        ///< Of the model points within icp_max_distance of the scene.
  double inlier_ratio = 0;  ///< Share of model points within 1.5 voxels of a scene point.
};

/// Points spread over a mesh's surface, about `spacing_m` apart (area-weighted sampling, seeded).
std::vector<Eigen::Vector3f> sample_surface(const constraints::TriangleMesh& mesh, double spacing_m);

class CadMatcher {
 public:
  /// model_points in the model frame [m].
  CadMatcher(const std::vector<Eigen::Vector3f>& model_points, const CadMatchConfig& config = {});
  ~CadMatcher();

  /// With a guess: ICP from it. Without: FPFH features and SampleConsensusPrerejective for a
  /// global hypothesis, then ICP. None when no hypothesis reaches the inlier fraction.
  std::optional<CadMatch> match(const std::vector<Eigen::Vector3f>& scene_points,
                                const std::optional<Eigen::Isometry3d>& guess_scene_model = std::nullopt) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::perception
