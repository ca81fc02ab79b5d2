#include "vfix/constraints/occupancy.hpp"

#include <octomap/OcTree.h>

#include <cmath>
#include <stdexcept>

namespace vfix::constraints {

using Eigen::Vector3d;

std::unique_ptr<octomap::OcTree> build_occupancy_tree(const std::vector<Vector3d>& points_base,
                                                      const Vector3d& sensor_origin_base, double resolution_m,
                                                      double max_range_m) {
  if (!(resolution_m > 0.0)) throw std::invalid_argument("build_occupancy_tree: resolution must be > 0");
  if (!sensor_origin_base.allFinite()) throw std::invalid_argument("build_occupancy_tree: sensor origin not finite");
  auto tree = std::make_unique<octomap::OcTree>(resolution_m);
  insert_into_occupancy_tree(*tree, points_base, sensor_origin_base, max_range_m);
  return tree;
}

void insert_into_occupancy_tree(octomap::OcTree& tree, const std::vector<Vector3d>& points_base,
                                const Vector3d& sensor_origin_base, double max_range_m) {
  if (!sensor_origin_base.allFinite())
    throw std::invalid_argument("insert_into_occupancy_tree: sensor origin not finite");
  octomap::Pointcloud cloud;
  cloud.reserve(points_base.size());
  for (const Vector3d& p : points_base) {
    if (p.allFinite()) cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  const octomap::point3d origin(static_cast<float>(sensor_origin_base.x()), static_cast<float>(sensor_origin_base.y()),
                                static_cast<float>(sensor_origin_base.z()));
  tree.insertPointCloud(cloud, origin, max_range_m);
}

std::vector<Vector3d> occupied_voxel_centres(const octomap::OcTree& tree) {
  std::vector<Vector3d> centres;
  const double res = tree.getResolution();
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const Vector3d c(it.getX(), it.getY(), it.getZ());
    const int n = static_cast<int>(std::lround(it.getSize() / res));
    if (n <= 1) {
      centres.push_back(c);
      continue;
    }
    const Vector3d first = c - Vector3d::Constant(0.5 * it.getSize() - 0.5 * res);
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) centres.push_back(first + res * Vector3d(i, j, k));
  }
  return centres;
}

std::shared_ptr<const DistanceGrid> build_occupancy_grid(const octomap::OcTree& tree,
                                                         const std::vector<OccupancyExclusion>& exclusions,
                                                         const OccupancyConfig& config, double margin_m) {
  std::vector<Vector3d> kept;
  for (const Vector3d& c : occupied_voxel_centres(tree)) {
    bool excluded = false;
    for (const OccupancyExclusion& e : exclusions) {
      const double dx = c.x() - e.p_base.x(), dy = c.y() - e.p_base.y();
      if (dx * dx + dy * dy < e.radius_m * e.radius_m && c.z() < e.p_base.z() + e.above_m) {
        excluded = true;
        break;
      }
    }
    if (!excluded) kept.push_back(c);
  }
  if (kept.empty()) return nullptr;
  Vector3d lo = kept.front(), hi = kept.front();
  for (const Vector3d& c : kept) {
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  const Vector3d grow = Vector3d::Constant(margin_m);
  return std::make_shared<const DistanceGrid>(
      build_ball_distance_grid(kept, 0.5 * tree.getResolution(), lo - grow, hi + grow, config.cell_m));
}

}  // namespace vfix::constraints
