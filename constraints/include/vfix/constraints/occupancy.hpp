#pragma once
// The "everything else" fixture: occupied space seen by the camera that is no known part.

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "vfix/constraints/distance_grid.hpp"
#include "vfix/constraints/part.hpp"
#include "vfix/constraints/task_config.hpp"

namespace octomap {
class OcTree;
}

namespace vfix::constraints {

/// An octree of the points (base frame [m]) seen from sensor_origin_base: rays mark free space,
/// end points occupied (octomap's insertPointCloud). max_range_m < 0: unlimited.
std::unique_ptr<octomap::OcTree> build_occupancy_tree(const std::vector<Eigen::Vector3d>& points_base,
                                                      const Eigen::Vector3d& sensor_origin_base, double resolution_m,
                                                      double max_range_m = -1.0);

/// Adds the points of one more view to `tree` (the same rays: a part that moved is cleared from
/// where it stood as the new view sees through it).
void insert_into_occupancy_tree(octomap::OcTree& tree, const std::vector<Eigen::Vector3d>& points_base,
                                const Eigen::Vector3d& sensor_origin_base, double max_range_m = -1.0);

/// Centres of the occupied voxels at the tree's finest resolution (pruned leaves are expanded).
std::vector<Eigen::Vector3d> occupied_voxel_centres(const octomap::OcTree& tree);

/// Space around a known part that the occupancy fixture leaves to the part's own fixture: a
/// vertical cylinder of `radius_m` around its reference point, from below up to `above_m` over it.
struct OccupancyExclusion {
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();
  double radius_m = 0.03;
  double above_m = 0.02;
};

/// The distance grid of the occupied voxels (each a ball of half the voxel size) outside every
/// exclusion, covering them grown by `margin_m`. Null when nothing is left.
std::shared_ptr<const DistanceGrid> build_occupancy_grid(const octomap::OcTree& tree,
                                                         const std::vector<OccupancyExclusion>& exclusions,
                                                         const OccupancyConfig& config, double margin_m);

}  // namespace vfix::constraints
