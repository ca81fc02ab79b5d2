#include <gtest/gtest.h>

#include <random>

#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/perception/cad_matcher.hpp"

namespace vfix::perception {
namespace {

using Eigen::Vector3d;
using Eigen::Vector3f;

// What a camera above sees of a model placed at T: its upward-facing half, noisy, on a table.
std::vector<Vector3f> synthetic_scene(const std::vector<Vector3f>& model, const Eigen::Isometry3d& T) {
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.0003f);
  std::vector<Vector3f> scene;
  const Vector3d centre = T.translation();
  for (const auto& p : model) {
    const Vector3d q = T * p.cast<double>();
    if (q.z() < centre.z() + 0.002 && std::abs(q.x() - centre.x()) < 0.02) continue;  // a hidden side
    scene.push_back(q.cast<float>() + Vector3f(noise(rng), noise(rng), noise(rng)));
  }
  for (double x = -0.06; x <= 0.06; x += 0.002)
    for (double y = -0.06; y <= 0.06; y += 0.002) scene.push_back((centre + Vector3d(x, y, 0)).cast<float>());
  return scene;
}

constraints::TriangleMesh block() { return constraints::make_block_with_hole(0.06, 0.045, 0.03, 0.0075, 0.02); }

TEST(CadMatcher, RefinesAGuessOnASyntheticCluster) {
  const auto model = sample_surface(block(), 0.0015);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.6, Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Vector3d(0.5, -0.05, 0.02);
  const auto scene = synthetic_scene(model, T);
  Eigen::Isometry3d guess = T;
  guess.linear() = Eigen::AngleAxisd(0.6 + 0.15, Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() += Vector3d(0.004, -0.003, 0.002);
  CadMatchConfig config;
  config.voxel_m = 0.002;
  const CadMatcher matcher(model, config);
  const auto m = matcher.match(scene, guess);
  ASSERT_TRUE(m.has_value());
  EXPECT_LT((m->T_scene_model.translation() - T.translation()).norm(), 0.001);
  EXPECT_LT(Eigen::AngleAxisd(m->T_scene_model.linear().transpose() * T.linear()).angle(), 0.02);
  EXPECT_GT(m->inlier_ratio, 0.9);
}

TEST(CadMatcher, UprightModeKeepsTheGuessAxisAndHeight) {
  const auto model = sample_surface(block(), 0.0015);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Vector3d(0.5, 0.0, 0.0);
  Eigen::Isometry3d guess = T;
  guess.linear() = Eigen::AngleAxisd(0.4, Vector3d::UnitZ()).toRotationMatrix();
  guess.translation() += Vector3d(0.003, 0.002, 0.0);
  CadMatchConfig config;
  config.voxel_m = 0.002;
  config.upright = true;
  const auto m = CadMatcher(model, config).match(synthetic_scene(model, T), guess);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR((m->T_scene_model.linear() * Vector3d::UnitZ()).z(), 1.0, 1e-6) << "still standing";
  EXPECT_NEAR(m->T_scene_model.translation().z(), 0.0, 1e-6) << "height kept";
  EXPECT_LT((m->T_scene_model.translation() - T.translation()).norm(), 0.001);
  EXPECT_LT(Eigen::AngleAxisd(m->T_scene_model.linear().transpose() * T.linear()).angle(), 0.02);
}

TEST(CadMatcher, FindsThePoseWithoutAGuess) {
  const auto model = sample_surface(block(), 0.0015);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(-1.1, Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Vector3d(0.45, 0.02, 0.0);
  const CadMatcher matcher(model);
  const auto m = matcher.match(synthetic_scene(model, T));
  ASSERT_TRUE(m.has_value());
  // The block is symmetric, its hole is not ambiguous: compare where the hole's centre lands.
  const Vector3d hole(0, 0, 0.03);
  EXPECT_LT((m->T_scene_model * hole - T * hole).norm(), 0.002);
  EXPECT_GT(m->inlier_ratio, 0.8);
}

// Real scan data shipped by Debian's opencv-doc: the parasaurolophus model and a real range
// scan of a scene that contains it (units: millimetres).
TEST(CadMatcher, FindsTheParasaurolophusInARealScan) {
  const std::string dir = std::string(VFIX_OPENCV_DATA) + "/../surface_matching/data";
  const auto model_mesh = constraints::load_triangle_mesh(dir + "/parasaurolophus_6700.ply", 0.001);
  const auto scene_mesh = constraints::load_triangle_mesh(dir + "/rs1_normals.ply", 0.001);
  std::vector<Vector3f> model, scene;
  for (const auto& v : model_mesh.vertices_m) model.push_back(v.cast<float>());
  for (const auto& v : scene_mesh.vertices_m) scene.push_back(v.cast<float>());
  // Parameters from a search on this pair (4 mm voxels, FPFH over 35 mm): one consistent answer.
  CadMatchConfig config;
  config.voxel_m = 0.004;
  config.normal_radius_m = 0.012;
  config.feature_radius_m = 0.035;
  config.icp_max_distance_m = 0.008;
  config.ransac_iterations = 100000;
  config.similarity = 0.85;
  config.inlier_fraction = 0.15;  // a scan shows about half of a full model, minus occlusion
  const CadMatcher matcher(model, config);
  const auto m = matcher.match(scene);
  ASSERT_TRUE(m.has_value());
  RecordProperty("inlier_ratio", std::to_string(m->inlier_ratio));
  RecordProperty("rmse_mm", std::to_string(m->rmse_m * 1000));
  EXPECT_GT(m->inlier_ratio, 0.5) << "most of the model's visible side lies on the scan";
  EXPECT_LT(m->rmse_m, 0.004);
  // The baseline: ICP alone from the model's own frame does not get there.
  const auto unmoved = matcher.match(scene, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(unmoved.has_value());
  EXPECT_LT(unmoved->inlier_ratio, 0.5 * m->inlier_ratio);
  // And the global search is not luck: a second run lands on the same pose.
  const auto again = matcher.match(scene);
  ASSERT_TRUE(again.has_value());
  EXPECT_LT((again->T_scene_model.translation() - m->T_scene_model.translation()).norm(), 0.003);
  EXPECT_LT(Eigen::AngleAxisd(again->T_scene_model.linear().transpose() * m->T_scene_model.linear()).angle(), 0.05);
}

}  // namespace
}  // namespace vfix::perception
