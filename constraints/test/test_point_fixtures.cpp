#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "vfix/constraints/fixture_set.hpp"

namespace vfix::constraints {
namespace {

using Eigen::Vector3d;

Part part(int id, const std::string& cls, const Vector3d& p) {
  Part out;
  out.track_id = id;
  out.class_name = cls;
  out.p_base = p;
  return out;
}

PartSet scene() {
  PartSet s;
  s.stamp_s = 1.0;
  s.parts = {part(1, "bolt", {0.50, 0.02, 0.06}), part(2, "bolt", {0.54, 0.02, 0.06}),
             part(3, "bolt", {0.52, -0.03, 0.06}), part(4, "fixture", {0.46, -0.04, 0.045})};
  return s;
}

std::shared_ptr<const FixtureSet> build(const PartSet& s, TaskConfig c = TaskConfig::defaults()) {
  FixtureSetBuilder b(std::move(c));
  return b.build(s);
}

TEST(PointFixture, AttractsAlongTheLineWithTheProfilesMagnitude) {
  PartSet s;
  s.parts = {part(7, "bolt", {0.5, 0.0, 0.05})};
  const auto set = build(s);
  const Vector3d p(0.51, 0.005, 0.06);
  const Vector3d f = set->force(p, TaskState::free());
  const Vector3d r = p - s.parts[0].p_base;
  EXPECT_NEAR(f.norm(), TaskConfig::defaults().profile.magnitude(r.norm()), 1e-12);
  EXPECT_NEAR(f.normalized().dot(-r.normalized()), 1.0, 1e-12) << "points at the part";
}

// A hole's axis: above its top the goal pulls towards the top centre as a point does; once the
// held end is below it, only across the axis (never back up), and F = -grad V still holds.
TEST(PointFixture, AnAxisGoalCentresWhatIsInTheHoleWithoutPullingItUp) {
  TaskConfig axis = TaskConfig::defaults();
  axis.classes["fixture"].attract_to = AttractTo::kAxis;
  PartSet s = scene();
  s.table_plane_base = Eigen::Vector4d(0, 0, 1, -0.015);  // the block's top 3 cm above the table
  const auto point_set = build(s), axis_set = build(s, axis);
  const TaskState holding = TaskState::holding(1);
  const Vector3d top = s.parts[3].p_base;

  const Vector3d above = top + Vector3d(0.004, -0.003, 0.02);
  EXPECT_LT((axis_set->unsaturated_force(above, holding) - point_set->unsaturated_force(above, holding)).norm(), 1e-12);
  const Vector3d in_hole = top + Vector3d(0.003, 0.0, -0.012);
  const Vector3d f = axis_set->unsaturated_force(in_hole, holding);
  EXPECT_GT(point_set->unsaturated_force(in_hole, holding).z(), 0.1) << "a point goal pulls the end back up";
  // The other bolts still repel a little; the goal's own share has no vertical part.
  TaskConfig goal_only = axis;
  goal_only.classes["bolt"].holding = Role::kNone;
  const Vector3d g = build(s, goal_only)->unsaturated_force(in_hole, holding);
  EXPECT_NEAR(g.z(), 0.0, 1e-12);
  EXPECT_LT(g.x(), -0.1) << "towards the axis";
  EXPECT_NEAR(g.norm(), axis.classes["fixture"].profile.magnitude(0.003), 1e-12);
  EXPECT_NEAR(f.x(), g.x(), 0.05);

  const double h = 1e-6;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> off(-0.02, 0.02);
  for (int i = 0; i < 200; ++i) {
    const Vector3d p = top + Vector3d(off(rng), off(rng), off(rng));
    Vector3d grad;
    for (int a = 0; a < 3; ++a) {
      Vector3d dp = Vector3d::Zero();
      dp[a] = h;
      grad[a] = (axis_set->potential(p + dp, holding) - axis_set->potential(p - dp, holding)) / (2 * h);
    }
    EXPECT_LT((axis_set->unsaturated_force(p, holding) + grad).norm(), 1e-5) << p.transpose();
  }
  // Without a table the axis is unknown: the goal is its point.
  s.table_plane_base = Eigen::Vector4d::Zero();
  EXPECT_LT(
      (build(s, axis)->unsaturated_force(in_hole, holding) - build(s)->unsaturated_force(in_hole, holding)).norm(),
      1e-12);
}

TEST(PointFixture, ForceIsMinusTheGradientOfThePotential) {
  const auto set = build(scene());
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> x(0.44, 0.58), y(-0.07, 0.06), z(0.04, 0.10);
  const double h = 1e-6;
  for (const TaskState& state : {TaskState::free(), TaskState::holding(1), TaskState::holding(3)}) {
    for (int i = 0; i < 200; ++i) {
      const Vector3d p(x(rng), y(rng), z(rng));
      Vector3d grad;
      for (int a = 0; a < 3; ++a) {
        Vector3d dp = Vector3d::Zero();
        dp[a] = h;
        grad[a] = (set->potential(p + dp, state) - set->potential(p - dp, state)) / (2 * h);
      }
      const Vector3d f = set->unsaturated_force(p, state);
      EXPECT_LT((f + grad).norm(), 1e-5 * std::max(1.0, f.norm())) << "at " << p.transpose();
    }
  }
}

TEST(PointFixture, RepulsionIsTheMirrorOfAttraction) {
  PartSet s;
  s.parts = {part(1, "bolt", {0.5, 0.0, 0.05})};
  const auto set = build(s);
  // While another part (id 99) is held, a bolt repels with the same K and lambda.
  const Vector3d p(0.512, -0.004, 0.058);
  EXPECT_LT((set->force(p, TaskState::free()) + set->force(p, TaskState::holding(99))).norm(), 1e-12);
}

TEST(PointFixture, SymmetricPartsGiveASymmetricField) {
  PartSet s;
  s.parts = {part(1, "bolt", {0.50, 0.03, 0.05}), part(2, "bolt", {0.50, -0.03, 0.05})};
  const auto set = build(s);
  const Vector3d on_plane(0.51, 0.0, 0.06);
  EXPECT_NEAR(set->force(on_plane, TaskState::free()).y(), 0.0, 1e-12);
  const Vector3d a = set->force({0.51, 0.012, 0.06}, TaskState::free());
  const Vector3d b = set->force({0.51, -0.012, 0.06}, TaskState::free());
  EXPECT_NEAR(a.x(), b.x(), 1e-12);
  EXPECT_NEAR(a.y(), -b.y(), 1e-12);
  EXPECT_NEAR(a.z(), b.z(), 1e-12);
}

TEST(PointFixture, FieldsSuperpose) {
  const PartSet all = scene();
  PartSet first = all, second = all;
  first.parts.resize(2);
  second.parts.erase(second.parts.begin(), second.parts.begin() + 2);
  const auto s_all = build(all), s1 = build(first), s2 = build(second);
  for (const Vector3d& p : {Vector3d(0.5, 0.0, 0.07), Vector3d(0.53, 0.01, 0.065), Vector3d(0.47, -0.03, 0.05)}) {
    for (const TaskState& st : {TaskState::free(), TaskState::holding(2)}) {
      const Vector3d sum = s1->unsaturated_force(p, st) + s2->unsaturated_force(p, st);
      EXPECT_LT((s_all->unsaturated_force(p, st) - sum).norm(), 1e-12);
    }
  }
}

TEST(PointFixture, TotalForceIsSaturatedWithoutTurning) {
  TaskConfig c = TaskConfig::defaults();
  c.saturation_N = 2.0;
  PartSet s;
  for (int i = 0; i < 8; ++i) s.parts.push_back(part(i, "bolt", {0.5 + 0.001 * i, 0.0, 0.05}));
  const auto set = build(s, c);
  const Vector3d p(0.48, 0.0, 0.05);
  const Vector3d raw = set->unsaturated_force(p, TaskState::free());
  const Vector3d sat = set->force(p, TaskState::free());
  ASSERT_GT(raw.norm(), 2.0);
  EXPECT_NEAR(sat.norm(), 2.0, 1e-12);
  EXPECT_NEAR(sat.normalized().dot(raw.normalized()), 1.0, 1e-12);
}

TEST(PointFixture, SmoothCoreHasNoJumpAndSettlesOnTheTarget) {
  PartSet s;
  s.parts = {part(1, "bolt", {0.5, 0.0, 0.05})};
  const auto set = build(s);
  const double rc = TaskConfig::defaults().profile.core_radius_m;
  EXPECT_EQ(set->force({0.5, 0.0, 0.05}, TaskState::free()).norm(), 0.0);
  // Crossing the centre along x, the force changes by at most stiffness * step per step.
  const double step = 1e-5;
  const double k = TaskConfig::defaults().profile.core_stiffness_N_per_m();
  Vector3d prev = set->force({0.5 - 2 * rc, 0.0, 0.05}, TaskState::free());
  for (double x = -2 * rc + step; x <= 2 * rc; x += step) {
    const Vector3d f = set->force({0.5 + x, 0.0, 0.05}, TaskState::free());
    EXPECT_LT((f - prev).norm(), 1.01 * k * step + 1e-12) << "jump at x = " << x;
    prev = f;
  }
}

TEST(PointFixture, NonFiniteToolPositionGivesZeroNotNaN) {
  const auto set = build(scene());
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (const Vector3d& p : {Vector3d(nan, 0, 0), Vector3d(0.5, inf, 0.05), Vector3d(0.5, 0, -inf)}) {
    const Vector3d f = set->force(p, TaskState::free());
    EXPECT_TRUE(f.allFinite());
    EXPECT_EQ(f.norm(), 0.0);
    EXPECT_EQ(set->potential(p, TaskState::free()), 0.0);
  }
}

TEST(PointFixture, EmptySetGivesZero) {
  const auto set = build(PartSet{});
  EXPECT_EQ(set->force({0.5, 0.0, 0.05}, TaskState::free()).norm(), 0.0);
  EXPECT_EQ(set->force({0.5, 0.0, 0.05}, TaskState::holding(3)).norm(), 0.0);
}

TEST(FixtureSetBuilder, RejectsBadPartsNamingThem) {
  auto expect_error = [](PartSet s, const std::string& needle) {
    FixtureSetBuilder b(TaskConfig::defaults());
    try {
      b.build(s);
      FAIL() << "accepted a part set that should fail with " << needle;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  PartSet s = scene();
  s.parts[1].p_base.y() = std::numeric_limits<double>::quiet_NaN();
  expect_error(s, "part 2 (bolt): position is not finite");
  s = scene();
  s.parts[0].class_name = "nut";
  expect_error(s, "class 'nut' is not in the task file (known classes: bolt, fixture)");
  s = scene();
  s.parts[2].track_id = 1;
  expect_error(s, "track id repeated");
}

TEST(FixtureSetBuilder, VersionsIncrease) {
  FixtureSetBuilder b(TaskConfig::defaults());
  const auto a = b.build(scene());
  const auto c = b.build(scene());
  EXPECT_LT(a->version(), c->version());
  EXPECT_EQ(c->stamp_s(), 1.0);
}

}  // namespace
}  // namespace vfix::constraints
