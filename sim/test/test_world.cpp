// The simulated slave world: impedance tracking, the wrist sensor untared and tared, grasping a bolt and
// dropping it into the fixture's hole.
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>

#include "vfix/sim/world.hpp"
#include "vfix/teleop/bilateral_channel.hpp"

namespace vfix::sim {
namespace {

using Eigen::Vector3d;

struct WorldFixture : ::testing::Test {
  void SetUp() override {
    std::mt19937 rng(11);
    scene = random_scene(SceneRandomization{}, rng);
    rig.width = 320;
    rig.height = 240;
    dir = std::filesystem::temp_directory_path() / ("vfix_test_sim_world_" + std::to_string(::getpid()));
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() = Vector3d(scene.table_centre_xy.x(), scene.table_centre_xy.y(), scene.table_height_m + 0.15);
    world = std::make_unique<SimWorld>(scene, rig, SimWorldConfig{}, start, dir.string());
  }
  void TearDown() override { std::filesystem::remove_all(dir); }

  // Moves the set-point to p along a straight line over `seconds`, then holds for `settle`.
  void move_to(const Vector3d& p, double seconds, double settle = 0.3) {
    const Vector3d from = world->arm().read().T_base_tool.translation();
    const int n = static_cast<int>(seconds / 0.001), m = static_cast<int>(settle / 0.001);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int k = 1; k <= n + m; ++k) {
      T.translation() = from + std::min(1.0, static_cast<double>(k) / n) * (p - from);
      world->arm().command(T);
      world->step();
    }
  }

  // Goes down to the bolt's head, closes the gripper on it and lifts it 8 cm.
  void grasp_and_lift(const SimBolt& bolt) {
    const Vector3d head = bolt.top_centre_base() - Vector3d(0, 0, 0.5 * bolt.head_height_m);
    move_to(head + Vector3d(0, 0, 0.06), 1.0);
    move_to(head, 0.8);
    world->set_gripper(1.0);
    move_to(head, 0.0, 0.5);
    ASSERT_EQ(world->grasped_bolt(), bolt.id);
    move_to(head + Vector3d(0, 0, 0.08), 1.0);
  }

  SimScene scene;
  StereoRigSpec rig;
  std::filesystem::path dir;
  std::unique_ptr<SimWorld> world;
};

TEST_F(WorldFixture, HangingGripperLoadsTheUntaredSensorWithItsWeight) {
  move_to(world->arm().read().T_base_tool.translation(), 0.0, 0.5);
  const Vector3d F = world->arm().read().F_ext_base_N;
  EXPECT_NEAR(F.z(), -0.9 * 9.81, 0.15);
  EXPECT_LT(F.head<2>().norm(), 0.05);
}

TEST_F(WorldFixture, ATaredWristReadsZeroHangingTheBoltsWeightHoldingAndItsBiasTurnsWithTheSensor) {
  const Vector3d p0 = world->arm().read().T_base_tool.translation();
  move_to(p0, 0.0, 0.5);
  world->tare_wrist();
  EXPECT_LT(world->arm().read().F_ext_base_N.norm(), 1e-9);
  move_to(p0, 0.0, 0.3);
  EXPECT_LT(world->arm().read().F_ext_base_N.norm(), 0.02) << "still hanging: nothing but noise";

  // Tilted by 0.1 rad about x, the gripper's weight keeps pointing down while the bias, held in
  // the sensor's frame, turns with it: the reading is the difference, about m g 0.1 across.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p0;
  T.linear() = Eigen::AngleAxisd(0.1, Vector3d::UnitX()).toRotationMatrix();
  for (int k = 0; k < 1500; ++k) {
    world->arm().command(T);
    world->step();
  }
  const double tilt = Eigen::AngleAxisd(world->T_base_tool().linear()).angle();
  ASSERT_GT(tilt, 0.08);
  const Vector3d across = world->F_ext_base_N();
  EXPECT_NEAR(across.norm(), 2 * 0.9 * 9.81 * std::sin(0.5 * tilt), 0.1);
  EXPECT_NEAR(world->arm().read().F_ext_base_N.y(), across.y(), 1e-12) << "the state reports the tared reading";

  // Back level and holding a bolt: the bolt's weight alone.
  T.linear().setIdentity();
  move_to(p0, 0.0, 1.0);
  const SimBolt& bolt = scene.bolts.front();
  ASSERT_NO_FATAL_FAILURE(grasp_and_lift(bolt));
  const double bolt_mass = 7850 * M_PI *
                           (std::pow(bolt.shank_radius_m, 2) * bolt.shank_length_m +
                            std::pow(0.5 * bolt.head_width_m, 2) * bolt.head_height_m);
  EXPECT_NEAR(world->arm().read().F_ext_base_N.z(), -bolt_mass * 9.81, 0.05);
}

// A brisk move of the hanging gripper: the tared wrist reads its inertia as a force of several
// newtons; the slave side, given the gripper's mass and the sensor's filter, takes most of it off
// again, so what it sends stays near the zero of a gripper touching nothing.
TEST_F(WorldFixture, ABriskMoveReadsAsNoContactOnceTheSlaveSideTakesTheGrippersInertiaOff) {
  const Vector3d p0 = world->arm().read().T_base_tool.translation();
  move_to(p0, 0.0, 0.5);
  world->tare_wrist();
  teleop::SlaveSideConfig config;
  config.wrist_load_mass_kg = SimWorldConfig{}.gripper_mass_kg;
  config.wrist_filter_hz = SimWorldConfig{}.ft_cutoff_hz;
  teleop::SlaveSide slave(world->arm(), config);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p0 + Vector3d(0.03, -0.02, 0.02);  // a step: the arm's full acceleration
  double raw_peak = 0, sent_peak = 0, raw_sq = 0, sent_sq = 0;
  for (int k = 0; k < 600; ++k) {
    world->arm().command(T);
    world->step();
    const devices::SlaveState sent = slave.cycle(nullptr).state;
    if (k < 2) continue;  // the estimate needs two velocities
    raw_sq += world->arm().read().F_ext_base_N.squaredNorm();
    sent_sq += sent.F_ext_base_N.squaredNorm();
    raw_peak = std::max(raw_peak, world->arm().read().F_ext_base_N.norm());
    sent_peak = std::max(sent_peak, sent.F_ext_base_N.norm());
  }
  // Not all of it: the fingers ride on their servos and lag the body (here 3.4 N RMS raw, 0.74 N sent).
  EXPECT_GT(raw_peak, 5.0) << "the step accelerates the gripper hard";
  EXPECT_LT(std::sqrt(sent_sq), 0.3 * std::sqrt(raw_sq));
  EXPECT_LT(sent_peak, 0.4 * raw_peak);
}

TEST_F(WorldFixture, ImpedanceTracksTheSetPointAndHasTheConfiguredStiffness) {
  const Vector3d p0 = world->arm().read().T_base_tool.translation();
  move_to(p0 + Vector3d(0.05, -0.03, 0.02), 0.5, 0.5);
  EXPECT_LT((world->arm().read().T_base_tool.translation() - (p0 + Vector3d(0.05, -0.03, 0.02))).norm(), 0.0005);
  // A 0.05 m step: damped at 0.7, the overshoot of a second-order system is about 4.6 %.
  const Vector3d p1 = world->arm().read().T_base_tool.translation();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p1 + Vector3d(0.05, 0, 0);
  double peak = 0;
  for (int k = 0; k < 800; ++k) {
    world->arm().command(T);
    world->step();
    peak = std::max(peak, world->arm().read().T_base_tool.translation().x() - p1.x());
  }
  EXPECT_GT(peak, 0.05 * 1.02);
  EXPECT_LT(peak, 0.05 * 1.08);
}

TEST_F(WorldFixture, GraspsABoltCarriesItAndDropsItIntoTheHole) {
  const SimBolt& bolt = scene.bolts.front();
  const Vector3d head = bolt.top_centre_base() - Vector3d(0, 0, 0.5 * bolt.head_height_m);
  move_to(head + Vector3d(0, 0, 0.06), 1.0);
  move_to(head, 0.8);
  const double before = world->arm().read().F_ext_base_N.z();
  world->set_gripper(1.0);
  move_to(head, 0.0, 0.5);
  ASSERT_EQ(world->grasped_bolt(), bolt.id);
  EXPECT_NEAR(world->gripper_gap_m(), bolt.head_width_m, 0.002);
  move_to(head + Vector3d(0, 0, 0.08), 1.0);
  // The bolt's weight now hangs on the sensor too (steel, its two cylinders).
  const double bolt_mass = 7850 * M_PI *
                           (std::pow(bolt.shank_radius_m, 2) * bolt.shank_length_m +
                            std::pow(0.5 * bolt.head_width_m, 2) * bolt.head_height_m);
  EXPECT_NEAR(world->arm().read().F_ext_base_N.z() - before, -bolt_mass * 9.81, 0.05);
  EXPECT_GT(world->T_base_bolt(bolt.id).translation().z(), scene.table_height_m + 0.07);

  // Over the hole, bolt bottom 5 mm into it, release.
  const SimFixture& f = scene.fixture;
  const Vector3d tcp_over_hole = f.top_centre_base() + Vector3d(0, 0, bolt.shank_length_m + 0.5 * bolt.head_height_m);
  move_to(tcp_over_hole + Vector3d(0, 0, 0.03), 1.5);
  move_to(tcp_over_hole - Vector3d(0, 0, 0.005), 0.8);
  world->set_gripper(0.0);
  move_to(tcp_over_hole - Vector3d(0, 0, 0.005), 0.0, 0.5);
  EXPECT_EQ(world->grasped_bolt(), -1);
  move_to(tcp_over_hole + Vector3d(0, 0, 0.05), 0.8, 0.5);
  const Vector3d bottom = world->T_base_bolt(bolt.id).translation();
  EXPECT_LT((bottom.head<2>() - f.top_centre_base().head<2>()).norm(), f.hole_radius_m);
  EXPECT_NEAR(bottom.z(), f.top_centre_base().z() - f.hole_depth_m, 0.002);
}

// Pressed onto the block beside the hole, the held bolt stays where the pads hold it. (At the
// weld's default stiffness a light bolt gave way by millimetres under such a push, which looked
// like a bolt going into the hole.) What the block's contact still gives way by is
// docs/limitations.md's.
TEST_F(WorldFixture, AHeldBoltPressedOntoTheBlockDoesNotSlipInTheGrip) {
  const SimBolt& bolt = scene.bolts.front();
  ASSERT_NO_FATAL_FAILURE(grasp_and_lift(bolt));
  const auto end_below_tool = [&] {
    return world->arm().read().T_base_tool.translation().z() - world->T_base_bolt(bolt.id).translation().z();
  };
  const double carried = end_below_tool();

  const SimFixture& f = scene.fixture;
  const Vector3d beside_hole = f.top_centre_base() + Vector3d(f.hole_radius_m + bolt.shank_radius_m + 0.006, 0, 0);
  const Vector3d touching = beside_hole + Vector3d(0, 0, carried);
  move_to(touching + Vector3d(0, 0, 0.03), 1.5);
  move_to(touching - Vector3d(0, 0, 0.025), 1.0, 0.5);
  EXPECT_GT(world->arm().read().F_ext_base_N.z(), 10.0) << "the arm presses the bolt onto the block";
  EXPECT_NEAR(end_below_tool(), carried, 0.001) << "the bolt slipped in the grip";
}

TEST_F(WorldFixture, ASilentArmStopsUpdatingItsState) {
  move_to(world->arm().read().T_base_tool.translation(), 0.0, 0.01);
  const double stamp = world->arm().read().stamp_s;
  world->set_arm_answering(false);
  move_to(world->arm().read().T_base_tool.translation(), 0.0, 0.05);
  EXPECT_EQ(world->arm().read().stamp_s, stamp);
}

}  // namespace
}  // namespace vfix::sim
