#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <random>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/occupancy.hpp"

namespace vfix::constraints {
namespace {

using Eigen::Vector3d;

// Surface points of an axis-aligned box [lo, hi], spaced `step` apart (what a camera would see).
void add_box_surface(const Vector3d& lo, const Vector3d& hi, double step, std::vector<Vector3d>* out) {
  const Eigen::Vector3i n = ((hi - lo) / step).array().round().cast<int>().max(1);
  for (int i = 0; i <= n.x(); ++i)
    for (int j = 0; j <= n.y(); ++j)
      for (int k = 0; k <= n.z(); ++k) {
        const bool on_face = i == 0 || i == n.x() || j == 0 || j == n.y() || k == n.z();  // no bottom
        if (on_face) out->push_back(lo + (hi - lo).cwiseQuotient(n.cast<double>()).cwiseProduct(Vector3d(i, j, k)));
      }
}

struct Scene {
  std::vector<Vector3d> points;
  Vector3d bolt_top{0.50, 0.00, 0.05};
};

Scene scene() {
  Scene s;
  add_box_surface({0.58, -0.02, 0.0}, {0.62, 0.02, 0.04}, 0.004, &s.points);      // a distractor box
  add_box_surface({0.495, -0.005, 0.0}, {0.505, 0.005, 0.05}, 0.003, &s.points);  // a bolt, as the octree sees it
  return s;
}

TEST(OccupancyTree, MarksSeenPointsOccupiedAndRaysFree) {
  const Scene s = scene();
  const Vector3d camera(0.5, 0.0, 0.5);
  const auto tree = build_occupancy_tree(s.points, camera, 0.005);
  const auto centres = occupied_voxel_centres(*tree);
  ASSERT_FALSE(centres.empty());
  for (const Vector3d& c : centres) {
    double nearest = 1e9;
    for (const Vector3d& p : s.points) nearest = std::min(nearest, (p - c).norm());
    EXPECT_LT(nearest, 0.0045) << "an occupied voxel with no point in it at " << c.transpose();
  }
  const auto* free_node = tree->search(0.5, 0.0, 0.3);  // on the ray from the camera to the bolt
  ASSERT_NE(free_node, nullptr);
  EXPECT_FALSE(tree->isNodeOccupied(free_node));
}

TEST(OccupancyGrid, DistancesMatchBruteForceAndPartsAreCutOut) {
  const Scene s = scene();
  const auto tree = build_occupancy_tree(s.points, {0.5, 0.0, 0.5}, 0.005);
  Part bolt;
  bolt.track_id = 1;
  bolt.class_name = "bolt";
  bolt.p_base = s.bolt_top;
  OccupancyConfig cfg;
  const auto grid = build_occupancy_grid(
      *tree, {OccupancyExclusion{bolt.p_base, cfg.exclusion_radius_m, cfg.exclusion_above_m}}, cfg, 0.05);
  ASSERT_NE(grid, nullptr);
  std::vector<Vector3d> kept;
  for (const Vector3d& c : occupied_voxel_centres(*tree)) {
    if (std::hypot(c.x() - bolt.p_base.x(), c.y() - bolt.p_base.y()) >= cfg.exclusion_radius_m) kept.push_back(c);
  }
  ASSERT_FALSE(kept.empty());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> x(0.52, 0.68), y(-0.06, 0.06), z(0.0, 0.09);
  std::vector<double> errors;
  while (errors.size() < 400) {
    const Vector3d p(x(rng), y(rng), z(rng));
    double ref = 1e9;
    for (const Vector3d& c : kept) ref = std::min(ref, (p - c).norm() - 0.0025);
    GridSample sample;
    // Where the tool centre can be: at least its radius from the obstacle.
    if (!grid->sample(p, &sample) || ref < cfg.cell_m) continue;
    errors.push_back(std::abs(sample.distance_m - ref));
  }
  std::sort(errors.begin(), errors.end());
  // Nodes are exact; between them, trilinear interpolation on the default 10 mm cell. Measured:
  // median 0.22 mm, 95th percentile 0.61 mm, max 1.2 mm.
  ASSERT_EQ(cfg.cell_m, 0.01);
  EXPECT_LT(errors[200], 0.0005);
  EXPECT_LT(errors[380], 0.001);
  EXPECT_LT(errors.back(), 0.002);
}

TEST(OccupancyFixture, RepelsFromUnknownObjectsButNotFromParts) {
  const Scene s = scene();
  const auto tree = build_occupancy_tree(s.points, {0.5, 0.0, 0.5}, 0.005);
  PartSet parts;
  Part bolt;
  bolt.track_id = 1;
  bolt.class_name = "bolt";
  bolt.p_base = s.bolt_top;
  parts.parts = {bolt};
  TaskConfig task = TaskConfig::defaults();
  FixtureSetBuilder builder(task);
  const auto with_occ = builder.build(parts, tree.get());
  const auto without_occ = builder.build(parts);
  ASSERT_TRUE(with_occ->has_occupancy());
  // 2 cm in front of the box's -x face, at mid height: pushed back (-x).
  const Vector3d near_box(0.56 - 0.0, 0.0, 0.02);
  const Vector3d f = with_occ->force(near_box, TaskState::free()) - without_occ->force(near_box, TaskState::free());
  EXPECT_LT(f.x(), -0.3);
  EXPECT_NEAR(f.y(), 0.0, 0.05);
  // Right above the bolt the tool meets only the bolt's own attraction, not its occupied voxels.
  const Vector3d above_bolt = s.bolt_top + Vector3d(0, 0, 0.012);
  EXPECT_LT((with_occ->force(above_bolt, TaskState::free()) - without_occ->force(above_bolt, TaskState::free())).norm(),
            1e-9);
}

TEST(OccupancyFixture, EmptyTreeAddsNothing) {
  octomap::OcTree tree(0.005);
  FixtureSetBuilder builder(TaskConfig::defaults());
  const auto set = builder.build(PartSet{}, &tree);
  EXPECT_FALSE(set->has_occupancy());
  EXPECT_EQ(set->force({0.5, 0, 0.05}, TaskState::free()).norm(), 0.0);
}

}  // namespace
}  // namespace vfix::constraints
