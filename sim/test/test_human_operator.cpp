// The human operator model's eyes (what a person takes from the monitor, when, and with which
// errors), what the left image of the world shows, and the paired comparison of a trial series.
// This file replaces the global operator new/delete to count allocations (malloc/free inside);
// GCC then sees free() on what it thinks came from the built-in operator new.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
#include <gtest/gtest.h>

#include <map>

#include <unistd.h>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <vector>

#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/human_operator.hpp"
#include "vfix/sim/operator_eyes.hpp"
#include "vfix/sim/paired_comparison.hpp"
#include "vfix/sim/stereo_camera.hpp"
#include "vfix/sim/world.hpp"

// Counts the allocations of this thread while counting is on (the model may run in the loop's
// thread: after construction it must not allocate). Under AddressSanitizer the sanitizer's own
// operator new serves part of the process, so the counting replacement is left out and the
// counting tests skip (they run in the Release tree).
#if defined(__SANITIZE_ADDRESS__)
#define VFIX_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define VFIX_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef VFIX_COUNT_ALLOCATIONS
#define VFIX_COUNT_ALLOCATIONS 1
#endif
namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;
}  // namespace
#if VFIX_COUNT_ALLOCATIONS
void* operator new(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

namespace vfix::sim {
namespace {

using Eigen::Vector3d;

ImageContent one_part_at(const Vector3d& p_camera, double capture_s, double delay_s, int id = 7) {
  ImageContent image;
  image.capture_s = capture_s;
  image.display_s = capture_s + delay_s;
  image.items.push_back({id, p_camera, 0.05});
  return image;
}

TEST(OperatorEyes, EstimatesComeAtGlanceRateAfterTheReactionTimeFromTheImageOnScreen) {
  EyesConfig c;
  c.glance_hz = 4;
  c.reaction_s = 0.2;
  OperatorEyes eyes(c);
  const double video_delay = 0.1;
  std::vector<double> known_at, captured;
  for (int k = 0; k <= 3000; ++k) {
    const double t = 0.001 * k;
    if (k % 33 == 0) eyes.show(one_part_at(Vector3d(0, 0, 0.4), t, video_delay));
    if (eyes.update(t)) {
      known_at.push_back(t);
      captured.push_back(eyes.latest()->capture_s);
    }
  }
  // The first glance at t = 0 finds no image on screen yet (the first is shown at 0.1 s).
  ASSERT_GE(known_at.size(), 10u);
  for (std::size_t i = 1; i < known_at.size(); ++i) EXPECT_NEAR(known_at[i] - known_at[i - 1], 0.25, 1.5e-3);
  for (std::size_t i = 0; i < known_at.size(); ++i) {
    // Known reaction_s after the glance, of an image that was on screen at the glance: captured
    // at least the video delay before it, and at most one frame (33 ms) older than that.
    const double glance = known_at[i] - c.reaction_s;
    EXPECT_LE(captured[i] + video_delay, glance + 1e-9);
    EXPECT_GT(captured[i] + video_delay, glance - 0.034);
  }
}

TEST(OperatorEyes, DepthIsBiasedForTheWholeTrialAcrossTheImageItIsNot) {
  EyesConfig c;
  c.glance_hz = 1000;  // a glance each millisecond: many samples of one view
  c.reaction_s = 0;
  c.depth_bias_sd_m = 0.006;
  c.depth_noise_sd_m = 0.002;
  c.lateral_sd_rad = 0.0025;
  double worst_bias = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    c.seed = seed;
    OperatorEyes eyes(c);
    const Vector3d p(0.05, -0.02, 0.4);
    eyes.show(one_part_at(p, 0, 0));
    const Vector3d ray = p.normalized();
    double along = 0, along2 = 0, across2 = 0;
    const int n = 2000;
    for (int k = 0; k < n; ++k) {
      eyes.update(0.001 * k);
      const Vector3d e = eyes.latest()->find(7)->p_camera_m - p;
      const double a = e.dot(ray);
      along += a;
      along2 += a * a;
      across2 += (e - a * ray).squaredNorm();
    }
    const double mean = along / n, sd_along = std::sqrt(along2 / n - mean * mean);
    const double sd_across = std::sqrt(across2 / (2 * n));
    EXPECT_NEAR(mean, eyes.depth_bias_m(7), 0.0003) << "seed " << seed << ": the bias stays";
    EXPECT_NEAR(sd_along, c.depth_noise_sd_m, 0.0003);
    EXPECT_NEAR(sd_across, c.lateral_sd_rad * p.norm(), 0.0002) << "about a millimetre across at 0.4 m";
    worst_bias = std::max(worst_bias, std::abs(eyes.depth_bias_m(7)));
  }
  EXPECT_GT(worst_bias, 0.005) << "over 20 operators some misjudge depth by more than 5 mm";
}

TEST(OperatorEyes, APartTheImageDoesNotShowIsNotEstimated) {
  OperatorEyes eyes(EyesConfig{});
  ImageContent image = one_part_at(Vector3d(0, 0, 0.4), 0, 0, 3);
  eyes.show(image);
  eyes.update(0.0);
  eyes.update(0.25);
  ASSERT_NE(eyes.latest(), nullptr);
  EXPECT_NE(eyes.latest()->find(3), nullptr);
  EXPECT_EQ(eyes.latest()->find(4), nullptr);
  eyes.show(ImageContent{0.3, 0.3, {}});  // the part left the view
  eyes.update(0.4);
  eyes.update(0.7);
  EXPECT_EQ(eyes.latest()->find(3), nullptr);
}

TEST(HumanOperator, SeesMovesAndActsWithoutAllocating) {
  if (!VFIX_COUNT_ALLOCATIONS) GTEST_SKIP() << "allocation counting is left out under AddressSanitizer";
  teleop::MasterSlaveMapping mapping(teleop::MappingConfig{}, Vector3d::Zero(), Vector3d(0.5, 0, 0.2),
                                     Eigen::Matrix3d::Identity());
  HumanOperatorConfig config;
  HumanOperator op(mapping, 4.5, Eigen::Matrix3d::Identity(), Vector3d(0, 0.1, 0.2), config);
  SimHapticMaster master(SimMasterConfig{});
  ImageContent image;
  image.items.push_back({1, Vector3d(0.01, 0.02, 0.35), 0.046});
  image.items.push_back({2, Vector3d(-0.03, 0.05, 0.38), 0.052});
  image.items.push_back({9, Vector3d(0.05, 0.01, 0.40), 0.0});
  const auto run = [&](int from, int to) {
    for (int k = from; k < to; ++k) {
      OperatorView view;
      view.t_s = 0.001 * k;
      if (k % 33 == 0) {
        image.capture_s = image.display_s = view.t_s;
        op.show(image);
      }
      op.act(view, master);
      master.step(0.001);
    }
  };
  run(0, 100);
  g_counting = true;
  g_allocations = 0;
  {
    std::vector<int> probe(16, 1);
    volatile int sink = probe[3];
    (void)sink;
  }
  ASSERT_EQ(g_allocations, 1) << "the counter sees an allocation";
  g_allocations = 0;
  run(100, 8000);
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_GE(op.target_bolt_id(), 1) << "it chose one of the bolts it saw";
  EXPECT_NE(std::string(op.activity()), "looking at the scene") << "and went to work";
}

// Pressing a part down onto a stop, the hand pushes against the stop's force and follows a
// sideways pull (a fixture centring the part); holding still, it follows any pull.
TEST(HumanOperator, YieldsToAPullExceptWhereItPushesBackAgainstItsOwnDirection) {
  const Vector3d down(0, 0, -1);
  const Vector3d on_the_rim(0.5, 0, 4.0);  // sideways 0.5 N, the stop's 4 N up
  const Vector3d y = yield_to_pull(on_the_rim, down, 0.7, 300.0);
  EXPECT_NEAR(y.x(), 0.7 * 0.5 / 300.0, 1e-12) << "it follows the sideways pull by trust x pull / stiffness";
  EXPECT_NEAR(y.z(), 0.0, 1e-12) << "and does not let the stop push it back up";
  const Vector3d onwards = yield_to_pull(Vector3d(0, 0, -1.0), down, 0.7, 300.0);
  EXPECT_NEAR(onwards.z(), -0.7 / 300.0, 1e-12) << "a pull the way it goes is followed";
  const Vector3d still = yield_to_pull(on_the_rim, Vector3d::Zero(), 1.0, 300.0);
  EXPECT_TRUE(still.isApprox(on_the_rim / 300.0)) << "holding still, full trust follows all of it";
  EXPECT_TRUE(yield_to_pull(on_the_rim, down, 0.0, 300.0).isZero()) << "trust 0 resists";
}

// Its eyes place the rim with an error of several millimetres; its hand knows where it stopped.
TEST(InsertionJudgement, TheFirstStopIsJudgedByEyeLaterOnesAgainstTheRimTheHandFelt) {
  InsertionJudgement judge(0.02);
  EXPECT_FALSE(judge.felt_rim());
  // Its eyes put the rim 7 mm too high: a stop on the rim looks 7 mm deep, not yet half the depth.
  EXPECT_FALSE(judge.in(0.007, 0.100)) << "7 mm below the believed rim is not half of a 20 mm hole";
  ASSERT_TRUE(judge.felt_rim());
  EXPECT_DOUBLE_EQ(judge.rim_height_m(), 0.100);
  // The same eyes now see a stop 12 mm below their rim, but the hand is where it stopped on the
  // rim before (shifted sideways): still the rim, whatever the eyes say.
  EXPECT_FALSE(judge.in(0.012, 0.0995));
  EXPECT_DOUBLE_EQ(judge.rim_height_m(), 0.100) << "the highest rim stop is kept";
  // 19 mm below the felt rim: on the hole's floor, even if the eyes believe it only 2 mm deep.
  EXPECT_TRUE(judge.in(0.002, 0.081));
}

TEST(InsertionJudgement, AFloorMistakenForTheRimIsCorrectedByAHigherStop) {
  InsertionJudgement judge(0.02);
  // Its eyes put the rim 12 mm too low: the bolt on the floor looks only 8 mm deep.
  EXPECT_FALSE(judge.in(0.008, 0.080));
  EXPECT_FALSE(judge.in(0.0, 0.080)) << "the floor again, against a 'rim' it felt there";
  EXPECT_FALSE(judge.in(-0.012, 0.100)) << "a real rim stop, 20 mm higher";
  EXPECT_DOUBLE_EQ(judge.rim_height_m(), 0.100);
  EXPECT_TRUE(judge.in(0.008, 0.080)) << "now the floor is recognised for what it is";
  EXPECT_THROW(InsertionJudgement(0.0), std::invalid_argument);
}

struct ImageOfTheWorld : ::testing::Test {
  void SetUp() override {
    std::mt19937 rng(5);
    scene = random_scene(SceneRandomization{}, rng);
    rig.width = 320;
    rig.height = 240;
    dir = std::filesystem::temp_directory_path() / ("vfix_test_human_" + std::to_string(::getpid()));
  }
  void TearDown() override { std::filesystem::remove_all(dir); }
  // The world with the tool placed so that the camera frames the layout's centre from `back_m`
  // behind and `up_m` above it.
  std::unique_ptr<SimWorld> world_from(double back_m, double up_m) {
    Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
    start.translation() =
        Vector3d(scene.table_centre_xy.x() - back_m, scene.table_centre_xy.y(), scene.table_height_m + up_m);
    return std::make_unique<SimWorld>(scene, rig, SimWorldConfig{}, start, dir.string());
  }
  SimScene scene;
  StereoRigSpec rig;
  std::filesystem::path dir;
};

TEST_F(ImageOfTheWorld, ShowsThePartsInViewWhereTheyAreAndNoneBehindTheCamera) {
  const auto world = world_from(0.16, 0.15);
  g_counting = true;
  g_allocations = 0;
  const ImageContent image = what_the_left_image_shows(*world, rig, 1.0, 0.05);
  g_counting = false;
  if (VFIX_COUNT_ALLOCATIONS) {
    EXPECT_EQ(g_allocations, 0) << "the image's content is built in place";
  }
  EXPECT_DOUBLE_EQ(image.display_s, 1.05);
  const Eigen::Isometry3d T_camera_base = world->T_base_camera().inverse();
  std::size_t parts = 0;
  for (const ImageItem& item : image.items) {
    if (item.table_mark) continue;
    ++parts;
    Vector3d truth = scene.fixture.top_centre_base();
    for (const SimBolt& b : scene.bolts)
      if (b.id == item.part_id) truth = b.top_centre_base();
    EXPECT_LT((item.p_camera_m - T_camera_base * truth).norm(), 1e-9) << "part " << item.part_id;
  }
  EXPECT_GE(parts, 2u) << "the start pose frames the layout";
  // Tool far ahead of the layout: the camera looks beyond it, no part is shown.
  const auto ahead = world_from(-0.30, 0.15);
  for (const ImageItem& item : what_the_left_image_shows(*ahead, rig, 1.0, 0.0).items)
    EXPECT_TRUE(item.table_mark) << "part " << item.part_id << " shown from ahead of the layout";
}

TEST_F(ImageOfTheWorld, TableMarksLieOnTheTableInViewAndStayWhereTheyAreWhenTheCameraMoves) {
  const auto near = world_from(0.16, 0.15), higher = world_from(0.14, 0.19);
  const double f = 0.5 * rig.height / std::tan(0.5 * rig.fovy_deg * M_PI / 180.0);
  std::map<int, Vector3d> seen_base;
  std::size_t shown = 0, fewest = kMaxTableMarks;
  for (const SimWorld* world : {near.get(), higher.get()}) {
    const Eigen::Isometry3d T_base_camera = world->T_base_camera();
    std::size_t marks = 0;
    for (const ImageItem& item : what_the_left_image_shows(*world, rig, 0.0, 0.0).items) {
      if (!item.table_mark) continue;
      ++marks;
      const Vector3d p = item.p_camera_m, p_base = T_base_camera * p;
      EXPECT_NEAR(p_base.z(), scene.table_height_m, 1e-9) << "on the table top";
      EXPECT_LT(std::abs(f * p.x() / p.z()), 0.5 * rig.width) << "in the image";
      EXPECT_LT(std::abs(f * p.y() / p.z()), 0.5 * rig.height) << "in the image";
      EXPECT_TRUE(world->line_of_sight(T_base_camera.translation(), p_base + Vector3d(0, 0, 0.001), -1));
      const auto [it, first] = seen_base.emplace(item.part_id, p_base);
      if (!first) {
        EXPECT_LT((it->second - p_base).norm(), 1e-9) << "mark " << item.part_id << " moved with the camera";
      }
    }
    EXPECT_GE(marks, 16u) << "a view of the table shows its grain";
    EXPECT_LE(marks, kMaxTableMarks);
    shown += marks;
    fewest = std::min(fewest, marks);
  }
  EXPECT_GE(shown - seen_base.size(), fewest / 2) << "the two views share most marks";
}

TEST_F(ImageOfTheWorld, APartHiddenBehindAnotherIsNotShown) {
  // A tall box between the camera and the first bolt.
  const auto world0 = world_from(0.16, 0.15);
  const Eigen::Isometry3d T_base_camera = world0->T_base_camera();
  const SimBolt& bolt = scene.bolts.front();
  ASSERT_TRUE(world0->line_of_sight(T_base_camera.translation(), bolt.top_centre_base(), bolt.id));
  SimDistractor wall;
  wall.shape = SimDistractor::Shape::kBox;
  const Vector3d mid = 0.5 * (T_base_camera.translation() + bolt.top_centre_base());
  wall.p_bottom_base = Vector3d(mid.x(), mid.y(), scene.table_height_m);
  wall.size_m = Vector3d(0.01, 0.08, mid.z() - scene.table_height_m + 0.05);
  scene.distractors = {wall};
  const auto world = world_from(0.16, 0.15);
  EXPECT_FALSE(world->line_of_sight(T_base_camera.translation(), bolt.top_centre_base(), bolt.id));
  for (const ImageItem& item : what_the_left_image_shows(*world, rig, 0.0, 0.0).items)
    EXPECT_NE(item.part_id, bolt.id) << "hidden behind the box";
}

TEST(PairedComparison, ExactSignedRankProbabilitiesAndMedians) {
  // Five positive differences: the largest W+ of 2^5 sign patterns, p = 2 / 32.
  PairedComparison r = compare_paired({2, 3, 4, 5, 6}, {1, 1, 1, 1, 1});
  EXPECT_EQ(r.pairs, 5u);
  EXPECT_DOUBLE_EQ(r.w_plus, 15);
  EXPECT_DOUBLE_EQ(r.p_two_sided, 2.0 / 32);
  EXPECT_DOUBLE_EQ(r.median_difference, 3);
  EXPECT_DOUBLE_EQ(r.median_a, 4);
  // The smallest one negative: W+ = 14; patterns with W+ >= 14: two of 32.
  r = compare_paired({0, 3, 4, 5, 6}, {1, 1, 1, 1, 1});
  EXPECT_DOUBLE_EQ(r.w_plus, 14);
  EXPECT_DOUBLE_EQ(r.p_two_sided, 4.0 / 32);
  // Zero differences are dropped, non-finite pairs left out; ties share the mid-rank.
  r = compare_paired({1, 5, 5, NAN, 3}, {1, 4, 6, 2, 3});
  EXPECT_EQ(r.pairs, 4u);
  EXPECT_EQ(r.nonzero, 2u);
  EXPECT_DOUBLE_EQ(r.w_plus, 1.5);
  EXPECT_DOUBLE_EQ(r.p_two_sided, 1.0);
  // No difference at all: nothing to test.
  r = compare_paired({1, 2}, {1, 2});
  EXPECT_DOUBLE_EQ(r.p_two_sided, 1.0);
  EXPECT_THROW(compare_paired({1}, {1, 2}), std::invalid_argument);
}

TEST(PairedComparison, TwentyPairsShiftedByNoiseAreSignificantAndUnshiftedAreNot) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 1);
  std::vector<double> a, b, c;
  for (int i = 0; i < 20; ++i) {
    const double base = 10 + 3 * noise(rng);
    a.push_back(base + 1.5 + 0.5 * noise(rng));
    b.push_back(base + 0.5 * noise(rng));
    c.push_back(base + 0.5 * noise(rng));
  }
  EXPECT_LT(compare_paired(a, b).p_two_sided, 0.001);
  EXPECT_GT(compare_paired(c, b).p_two_sided, 0.05);
}

}  // namespace
}  // namespace vfix::sim
