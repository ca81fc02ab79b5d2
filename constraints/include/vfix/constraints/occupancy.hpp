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

/// Centres of the occupied voxels at the tree's finest resolution (pruned leaves are expanded).
std::vector<Eigen::Vector3d> occupied_voxel_centres(const octomap::OcTree& tree);

/// The distance grid of the occupied voxels (each a ball of half the voxel size) that lie outside
/// every part's exclusion cylinder (vertical, radius exclusion_radius_m, up to exclusion_above_m
/// above the reference point), covering them grown by `margin_m`. Null when nothing is left.
std::shared_ptr<const DistanceGrid> build_occupancy_grid(const octomap::OcTree& tree, const std::vector<Part>& parts,
                                                         const OccupancyConfig& config, double margin_m);

}  // namespace vfix::constraints
