#include <gtest/gtest.h>

#include "vfix/constraints/task_config.hpp"
#include "vfix/constraints/task_phase.hpp"

#ifndef VFIX_DATA_DIR
#error "VFIX_DATA_DIR must point at data/"
#endif

namespace vfix::constraints {
namespace {

using Eigen::Vector3d;

std::string parse_error(const std::string& yaml) {
  try {
    parse_task_config(yaml, "task.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

TEST(TaskConfig, DefaultsAreThePapersTask) {
  const TaskConfig c = TaskConfig::defaults();
  EXPECT_EQ(c.class_config("bolt").free, Role::kAttract);
  EXPECT_EQ(c.class_config("bolt").holding, Role::kRepel);
  EXPECT_TRUE(c.class_config("bolt").graspable);
  EXPECT_EQ(c.class_config("fixture").free, Role::kNone);
  EXPECT_EQ(c.class_config("fixture").holding, Role::kAttract);
  EXPECT_LE(c.saturation_N, 12.0) << "the Omega 7's continuous force";
  EXPECT_NO_THROW(c.validate());
}

TEST(TaskConfig, TheShippedDefaultTaskFileEqualsTheBuiltInDefaults) {
  const TaskConfig file = load_task_config(std::string(VFIX_DATA_DIR) + "/tasks/default.yaml");
  const TaskConfig d = TaskConfig::defaults();
  EXPECT_EQ(file.saturation_N, d.saturation_N);
  EXPECT_EQ(file.capture_radius_m, d.capture_radius_m);
  EXPECT_EQ(file.blend_time_s, d.blend_time_s);
  EXPECT_EQ(file.tool_radius_m, d.tool_radius_m);
  EXPECT_EQ(file.goal_attracts_held_end, d.goal_attracts_held_end);
  ASSERT_EQ(file.classes.size(), d.classes.size());
  for (const auto& [name, cls] : d.classes) {
    const ClassConfig& f = file.class_config(name);
    EXPECT_EQ(f.free, cls.free) << name;
    EXPECT_EQ(f.holding, cls.holding) << name;
    EXPECT_EQ(f.graspable, cls.graspable) << name;
    EXPECT_EQ(f.profile.gain_N, cls.profile.gain_N) << name;
    EXPECT_EQ(f.profile.length_m, cls.profile.length_m) << name;
    EXPECT_EQ(f.profile.core_radius_m, cls.profile.core_radius_m) << name;
    EXPECT_EQ(f.profile.range_m, cls.profile.range_m) << name;
    EXPECT_EQ(f.exclusion_radius_m, cls.exclusion_radius_m) << name;
    EXPECT_EQ(f.attract_to, cls.attract_to) << name;
  }
  EXPECT_EQ(file.occupancy.enabled, d.occupancy.enabled);
  EXPECT_EQ(file.occupancy.profile.gain_N, d.occupancy.profile.gain_N);
  EXPECT_EQ(file.occupancy.profile.length_m, d.occupancy.profile.length_m);
  EXPECT_EQ(file.occupancy.profile.range_m, d.occupancy.profile.range_m);
  EXPECT_EQ(file.occupancy.exclusion_radius_m, d.occupancy.exclusion_radius_m);
  EXPECT_EQ(file.occupancy.exclusion_above_m, d.occupancy.exclusion_above_m);
  EXPECT_EQ(file.occupancy.cell_m, d.occupancy.cell_m);
}

TEST(TaskConfig, OverridesMergeIntoDefaults) {
  const TaskConfig c = parse_task_config(
      "perception: {anything: 1}\n"
      "fixtures:\n"
      "  saturation_N: 6\n"
      "  profile: {gain_N: 2.5}\n"
      "  classes:\n"
      "    nut: {free: attract, holding: none, graspable: true, length_m: 0.01}\n"
      "    cone: {free: repel, holding: repel}\n",
      "task.yaml");
  EXPECT_EQ(c.saturation_N, 6.0);
  EXPECT_EQ(c.classes.size(), 2u) << "a classes map replaces the default classes";
  EXPECT_EQ(c.class_config("nut").profile.length_m, 0.01);
  EXPECT_EQ(c.class_config("nut").profile.gain_N, 2.5) << "inherits the overridden default profile";
  EXPECT_EQ(c.class_config("cone").free, Role::kRepel);
  EXPECT_FALSE(c.class_config("cone").graspable);
  EXPECT_THROW(c.class_config("bolt"), std::invalid_argument);
}

TEST(TaskConfig, BadFilesAreErrorsNamingKeyAndLine) {
  std::string e = parse_error("fixtures:\n  saturaton_N: 5\n");
  EXPECT_NE(e.find("task.yaml:2"), std::string::npos) << e;
  EXPECT_NE(e.find("fixtures.saturaton_N: unknown key"), std::string::npos) << e;
  e = parse_error("fixtures:\n  classes:\n    bolt: {free: pull}\n");
  EXPECT_NE(e.find("fixtures.classes.bolt.free"), std::string::npos) << e;
  EXPECT_NE(e.find("attract, repel or none"), std::string::npos) << e;
  e = parse_error("fixtures:\n  classes:\n    bolt: {free: attract, gain_N: -2}\n");
  EXPECT_NE(e.find("gain_N"), std::string::npos) << e;
  e = parse_error("fixtures:\n  classes:\n    fixture: {holding: attract, attract_to: line}\n");
  EXPECT_NE(e.find("task.yaml:3"), std::string::npos) << e;
  EXPECT_NE(e.find("fixtures.classes.fixture.attract_to: expected point or axis, got 'line'"), std::string::npos) << e;
  EXPECT_EQ(parse_task_config("fixtures:\n  classes:\n    fixture: {holding: attract, attract_to: axis}\n", "t")
                .class_config("fixture")
                .attract_to,
            AttractTo::kAxis);
  e = parse_error("fixtures:\n  profile: {length_m: abc}\n");
  EXPECT_NE(e.find("expected a number"), std::string::npos) << e;
  e = parse_error("fixtures: [1, 2\n");
  EXPECT_NE(e.find("not valid YAML"), std::string::npos) << e;
  e = parse_error("fixtures:\n  saturation_N: 0\n");
  EXPECT_NE(e.find("saturation_N"), std::string::npos) << e;
  EXPECT_THROW(load_task_config("/nonexistent/task.yaml"), std::runtime_error);
}

// Three bolts and the fixture; the tool starts above bolt 1.
struct PhaseScene : ::testing::Test {
  PhaseScene() {
    PartSet s;
    auto add = [&](int id, const char* cls, Vector3d p) {
      Part part;
      part.track_id = id;
      part.class_name = cls;
      part.p_base = p;
      s.parts.push_back(part);
    };
    add(1, "bolt", {0.50, 0.00, 0.06});
    add(2, "bolt", {0.53, 0.00, 0.06});
    add(3, "bolt", {0.50, 0.04, 0.06});
    add(4, "fixture", {0.47, -0.02, 0.045});
    FixtureSetBuilder b(TaskConfig::defaults());
    set = b.build(s);
  }
  std::shared_ptr<const FixtureSet> set;
  const double dt = 0.001;
};

TEST_F(PhaseScene, ClosingNearABoltHoldsItAndOpeningReleases) {
  TaskPhaseTracker tracker(0.02, 0.2);
  const Vector3d near1(0.505, 0.0, 0.065);
  tracker.update(dt, false, false, near1, *set);
  EXPECT_EQ(tracker.state(), TaskState::free());
  tracker.update(dt, true, false, near1, *set);
  EXPECT_EQ(tracker.state(), TaskState::holding(1));
  tracker.update(dt, true, false, Vector3d(0.3, 0.3, 0.3), *set);
  EXPECT_EQ(tracker.state(), TaskState::holding(1)) << "stays held while closed";
  tracker.update(dt, false, false, near1, *set);
  EXPECT_EQ(tracker.state(), TaskState::free());
}

TEST_F(PhaseScene, ClosingAwayFromPartsOrNearTheFixtureHoldsNothing) {
  TaskPhaseTracker tracker(0.02, 0.2);
  tracker.update(dt, true, false, Vector3d(0.6, -0.1, 0.1), *set);
  EXPECT_EQ(tracker.state(), TaskState::free());
  tracker.update(dt, false, false, Vector3d(0.47, -0.02, 0.05), *set);
  tracker.update(dt, true, false, Vector3d(0.47, -0.02, 0.05), *set);
  EXPECT_EQ(tracker.state(), TaskState::free()) << "the fixture is not graspable";
  // Already closed when arriving at a bolt: no grasp without a closing edge.
  tracker.update(dt, true, false, Vector3d(0.5, 0.0, 0.062), *set);
  EXPECT_EQ(tracker.state(), TaskState::free());
}

TEST_F(PhaseScene, AnObjectTheGripperReportsAwayFromEveryTrackIsHeldUnseen) {
  TaskPhaseTracker tracker(0.02, 0.0);
  const Vector3d away(0.6, -0.1, 0.1);
  tracker.update(dt, true, false, away, *set);
  EXPECT_EQ(tracker.state(), TaskState::free()) << "closed on nothing";
  tracker.update(dt, true, true, away, *set);  // the fingers stopped on an object vision never saw
  EXPECT_EQ(tracker.state(), TaskState::holding_unseen());
  const Vector3d near2 = Vector3d(0.53, 0.0, 0.06) + Vector3d(0.008, 0, 0);
  EXPECT_GT(tracker.force(near2, *set).x(), 0.5) << "every bolt repels";
  tracker.update(dt, false, false, away, *set);
  EXPECT_EQ(tracker.state(), TaskState::free());
  // Reported while near a bolt: that bolt is held.
  const Vector3d near1(0.505, 0.0, 0.065);
  tracker.update(dt, true, false, Vector3d(0.3, 0.3, 0.3), *set);
  tracker.update(dt, true, true, near1, *set);
  EXPECT_EQ(tracker.state(), TaskState::holding(1));
}

TEST_F(PhaseScene, HoldingFlipsTheRolesAsInThePaper) {
  const TaskState held = TaskState::holding(1);
  const Vector3d near2 = Vector3d(0.53, 0.0, 0.06) + Vector3d(0.008, 0, 0);
  EXPECT_LT(set->force(near2, TaskState::free()).x(), -0.5) << "free: bolt 2 attracts";
  EXPECT_GT(set->force(near2, held).x(), 0.5) << "holding 1: bolt 2 repels";
  const Vector3d above_fixture = Vector3d(0.47, -0.02, 0.045) + Vector3d(0, 0, 0.02);
  EXPECT_GT(set->force(above_fixture, TaskState::free()).z(), -0.5);
  EXPECT_LT(set->force(above_fixture, held).z(), -0.5) << "holding: the fixture attracts";
  // The held bolt exerts nothing: near it only the others act.
  for (const Fixture& f : set->fixtures()) {
    if (f.track_id == 1) {
      EXPECT_EQ(f.role(held), Role::kNone);
    }
  }
  PartSet without1;
  for (const Fixture& f : set->fixtures()) {
    if (f.track_id == 1) continue;
    Part p;
    p.track_id = f.track_id;
    p.class_name = f.class_name;
    p.p_base = f.p_base;
    without1.parts.push_back(p);
  }
  FixtureSetBuilder b(TaskConfig::defaults());
  const auto others = b.build(without1);
  const Vector3d near1(0.505, 0.003, 0.062);
  EXPECT_LT((set->force(near1, held) - others->force(near1, held)).norm(), 1e-12);
}

TEST_F(PhaseScene, SwitchingBlendsWithoutAJump) {
  const double blend = 0.2;
  TaskPhaseTracker tracker(0.02, blend);
  const Vector3d p(0.51, 0.0, 0.065);  // near bolt 1 (grasped) and bolt 2
  tracker.update(dt, false, false, p, *set);
  const Vector3d before = tracker.force(p, *set);
  tracker.update(dt, true, false, p, *set);
  ASSERT_EQ(tracker.state(), TaskState::holding(1));
  EXPECT_TRUE(tracker.blending());
  const Vector3d target = set->force(p, TaskState::holding(1));
  ASSERT_GT((target - before).norm(), 1.0) << "the test needs a large change of field";
  Vector3d prev = tracker.force(p, *set);
  EXPECT_LT((prev - before).norm(), (target - before).norm() * 2 * dt / blend) << "first step is small";
  double largest_step = 0.0;
  for (double t = dt; t < blend + 0.01; t += dt) {
    tracker.update(dt, true, false, p, *set);
    const Vector3d f = tracker.force(p, *set);
    largest_step = std::max(largest_step, (f - prev).norm());
    prev = f;
  }
  EXPECT_LT(largest_step, (target - before).norm() * 1.01 * dt / blend);
  EXPECT_FALSE(tracker.blending());
  EXPECT_LT((prev - target).norm(), 1e-12) << "after the blend time, the new field alone";
}

TEST_F(PhaseScene, ToggleMidBlendStaysContinuous) {
  TaskPhaseTracker tracker(0.02, 0.2);
  const Vector3d p(0.505, 0.0, 0.064);
  tracker.update(dt, false, false, p, *set);
  Vector3d prev = tracker.force(p, *set);
  double largest_step = 0.0;
  // Close, open after 50 ms, close again after 30 ms: every step stays small.
  for (int k = 0; k < 600; ++k) {
    const bool closed = (k >= 10 && k < 60) || k >= 90;
    tracker.update(dt, closed, false, p, *set);
    const Vector3d f = tracker.force(p, *set);
    largest_step = std::max(largest_step, (f - prev).norm());
    prev = f;
  }
  const double span = (set->force(p, TaskState::free()) - set->force(p, TaskState::holding(1))).norm();
  EXPECT_LT(largest_step, 1.01 * span * dt / 0.2);
  EXPECT_EQ(tracker.state(), TaskState::holding(1));
  EXPECT_LT((prev - set->force(p, TaskState::holding(1))).norm(), 1e-12);
}

// Holding a 6 cm bolt by its head, the goal can pull on the bolt's lower end: the field felt at the
// tool is the goal's field at the end, found from the table the parts stand on.
TEST(TaskPhase, TheGoalCanPullOnTheHeldPartsEnd) {
  PartSet s;
  Part bolt, goal;
  bolt.track_id = 1;
  bolt.class_name = "bolt";
  bolt.p_base = Vector3d(0.50, 0.00, 0.06);
  goal.track_id = 4;
  goal.class_name = "fixture";
  goal.p_base = Vector3d(0.45, -0.05, 0.03);
  s.parts = {bolt, goal};
  s.table_plane_base = Eigen::Vector4d(0, 0, 2.0, 0);  // z = 0, normal not unit on purpose
  FixtureSetBuilder b(TaskConfig::defaults());
  const std::shared_ptr<const FixtureSet> set = b.build(s);
  EXPECT_EQ(set->table_plane_base(), s.table_plane_base);
  const Vector3d grasp(0.50, 0.00, 0.057);  // the pads at the head: 5.7 cm above the table
  for (const bool on_end : {false, true}) {
    TaskPhaseTracker tracker(0.02, 0.0, on_end);
    tracker.update(0.001, true, true, grasp, *set);
    ASSERT_EQ(tracker.state(), TaskState::holding(1));
    const Vector3d expected_offset = on_end ? Vector3d(0, 0, -0.057) : Vector3d::Zero();
    EXPECT_LT((tracker.state().held_end_from_tool_base - expected_offset).norm(), 1e-12);
    // Carried over the goal with the end 1 cm above it: the pull is the goal's at the end.
    const Vector3d p_tool = goal.p_base + Vector3d(0.004, 0, 0.01 + 0.057);
    TaskState end_only = TaskState::holding(1);
    end_only.held_end_from_tool_base = expected_offset;
    const Vector3d f = tracker.force(p_tool, *set);
    EXPECT_LT((f - set->force(p_tool, end_only)).norm(), 1e-12);
    if (on_end) {
      // Much stronger than on the tool 6.7 cm away, and centring: its horizontal part points to the goal.
      EXPECT_GT(f.norm(), 2.0 * set->force(p_tool, TaskState::holding(1)).norm());
      EXPECT_LT(f.x(), 0.0);
    }
  }
  // Without a known table the pull stays on the tool.
  s.table_plane_base.setZero();
  const std::shared_ptr<const FixtureSet> no_table = b.build(s);
  TaskPhaseTracker tracker(0.02, 0.0, true);
  tracker.update(0.001, true, true, grasp, *no_table);
  EXPECT_TRUE(tracker.state().held_end_from_tool_base.isZero());
}

TEST_F(PhaseScene, ZeroBlendTimeSwitchesAtOnce) {
  TaskPhaseTracker tracker(0.02, 0.0);
  const Vector3d p(0.505, 0.0, 0.064);
  tracker.update(dt, false, false, p, *set);
  tracker.update(dt, true, false, p, *set);
  EXPECT_FALSE(tracker.blending());
  EXPECT_LT((tracker.force(p, *set) - set->force(p, TaskState::holding(1))).norm(), 1e-12);
}

}  // namespace
}  // namespace vfix::constraints
