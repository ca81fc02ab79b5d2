// The simulated camera renders what its calibration says: checked through stereo and colour.
#include <gtest/gtest.h>

#include <map>

#include <unistd.h>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <string>

#include "vfix/perception/disparity.hpp"
#include "vfix/sim/povray_camera.hpp"
#include "vfix/sim/scene.hpp"
#include "vfix/sim/stereo_camera.hpp"

namespace vfix::sim {
namespace {

struct Rendered {
  SimScene scene;
  StereoRigSpec rig;
  Eigen::Isometry3d T_base_camera;
  cv::Mat left, right;
};

const Rendered& rendered() {
  static const Rendered r = [] {
    Rendered out;
    std::mt19937 rng(3);
    out.scene = random_scene(SceneRandomization{}, rng);
    out.rig.width = 640;
    out.rig.height = 480;
    // Per process: CTest runs each test of this file in a process of its own, in parallel.
    const auto dir = std::filesystem::temp_directory_path() / ("vfix_test_sim_scene_" + std::to_string(::getpid()));
    const std::string xml = write_scene_mjcf(out.scene, out.rig.width, out.rig.height, out.rig.fovy_deg, dir.string());
    SimStereoCamera camera(xml, out.rig);
    const Eigen::Vector3d target(out.scene.table_centre_xy.x(), out.scene.table_centre_xy.y(),
                                 out.scene.table_height_m);
    out.T_base_camera = look_at_from_above(target, 0.5, 0.3, 0.2);
    camera.render(out.T_base_camera, &out.left, &out.right);
    return out;
  }();
  return r;
}

Eigen::Vector2d project(const perception::StereoCalibration& c, const Eigen::Isometry3d& T_base_camera,
                        const Eigen::Vector3d& p_base, double* depth) {
  const Eigen::Vector3d p = T_base_camera.inverse() * p_base;
  *depth = p.z();
  return {c.left.P(0, 0) * p.x() / p.z() + c.left.P(0, 2), c.left.P(1, 1) * p.y() / p.z() + c.left.P(1, 2)};
}

TEST(SimStereoCamera, RendersBothImagesAtTheRigsSize) {
  const Rendered& r = rendered();
  ASSERT_EQ(r.left.size(), cv::Size(640, 480));
  ASSERT_EQ(r.right.size(), cv::Size(640, 480));
  cv::Scalar mean, stddev;
  cv::meanStdDev(r.left, mean, stddev);
  EXPECT_GT(stddev[1], 10.0) << "a textured table, not a blank image";
  EXPECT_GT(cv::norm(r.left, r.right, cv::NORM_L1), 0.0) << "the two cameras see different images";
}

TEST(SimStereoCamera, DisparityOfTheTableMatchesTheCalibration) {
  const Rendered& r = rendered();
  const perception::StereoCalibration calib = r.rig.calibration();
  perception::DisparityConfig config;
  config.num_disparities = 256;
  perception::DisparityMatcher matcher(config);
  const cv::Mat disparity = matcher.compute(r.left, r.right);
  // Table points between the parts: the predicted disparity f * B / Z against the measured one.
  std::vector<double> errors;
  for (double dx = -0.12; dx <= 0.12; dx += 0.02)
    for (double dy = -0.12; dy <= 0.12; dy += 0.02) {
      const Eigen::Vector3d p(r.scene.table_centre_xy.x() + dx, r.scene.table_centre_xy.y() + dy,
                              r.scene.table_height_m);
      bool near_object = false;
      for (const auto& b : r.scene.bolts) near_object |= (b.p_bottom_base - p).head<2>().norm() < 0.04;
      near_object |= (r.scene.fixture.p_bottom_base - p).head<2>().norm() < 0.07;
      for (const auto& d : r.scene.distractors) near_object |= (d.p_bottom_base - p).head<2>().norm() < 0.08;
      if (near_object) continue;
      double z = 0;
      const Eigen::Vector2d uv = project(calib, r.T_base_camera, p, &z);
      if (uv.x() < 5 || uv.y() < 5 || uv.x() > 635 || uv.y() > 475) continue;
      const float d = disparity.at<float>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
      if (!std::isfinite(d)) continue;
      errors.push_back(std::abs(d - calib.focal_px() * calib.baseline_m() / z));
    }
  ASSERT_GT(errors.size(), 20u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.3) << "median disparity error [px]";
}

TEST(SimStereoCamera, TheFixtureIsBlueWhereItProjects) {
  const Rendered& r = rendered();
  double z = 0;
  const Eigen::Vector2d uv = project(r.rig.calibration(), r.T_base_camera,
                                     r.scene.fixture.top_centre_base() + Eigen::Vector3d(0.015, 0, 0), &z);
  const cv::Vec3b bgr = r.left.at<cv::Vec3b>(static_cast<int>(uv.y()), static_cast<int>(uv.x()));
  EXPECT_GT(bgr[0], bgr[2] + 40) << "blue over red at the fixture's top face";
}

TEST(SimStereoCamera, GroundTruthListsWhatTheCamerasSee) {
  const Rendered& r = rendered();
  const auto all = ground_truth_in_view(r.scene, r.rig, r.T_base_camera, 0.5);
  ASSERT_FALSE(all.empty());
  for (const auto& g : all) EXPECT_EQ(g.stamp_s, 0.5);
  // Looking away from the table, nothing is seen.
  const Eigen::Isometry3d away = r.T_base_camera * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX());
  EXPECT_TRUE(ground_truth_in_view(r.scene, r.rig, away, 0.5).empty());
  // Aimed at one bolt, that bolt is seen.
  const SimBolt& b = r.scene.bolts.front();
  const auto close = ground_truth_in_view(r.scene, r.rig, look_at_from_above(b.top_centre_base(), 0.3, 0.0, 0.0), 0.5);
  bool has_bolt = false;
  for (const auto& g : close) has_bolt |= g.class_name == "bolt" && g.id == b.id;
  EXPECT_TRUE(has_bolt);
}

// Every number a random scene draws, in order: equal for equal seeds, different otherwise.
std::vector<double> drawn(const SimScene& s) {
  std::vector<double> v{
      s.table_height_m, s.table_centre_xy.x(), s.table_centre_xy.y(), s.light_dir.x(),
      s.light_dir.y(),  s.light_dir.z(),       s.light_intensity,     static_cast<double>(s.texture_seed)};
  for (const SimBolt& b : s.bolts) {
    v.insert(v.end(), {b.p_bottom_base.x(), b.p_bottom_base.y(), b.yaw_rad, b.shank_radius_m, b.shank_length_m,
                       b.head_width_m, b.head_height_m});
  }
  v.insert(v.end(), {s.fixture.p_bottom_base.x(), s.fixture.p_bottom_base.y(), s.fixture.yaw_rad});
  for (const SimDistractor& d : s.distractors) {
    v.insert(v.end(), {static_cast<double>(d.shape), d.p_bottom_base.x(), d.p_bottom_base.y(), d.yaw_rad, d.size_m.x(),
                       d.size_m.y(), d.size_m.z()});
  }
  return v;
}

TEST(SimScene, RandomScenesAreValidAndSeeded) {
  std::mt19937 a(9), b(9), c(10);
  const SimScene s1 = random_scene(SceneRandomization{}, a), s2 = random_scene(SceneRandomization{}, b);
  const SimScene s3 = random_scene(SceneRandomization{}, c);
  EXPECT_EQ(drawn(s1), drawn(s2)) << "the same seed draws the same scene";
  EXPECT_NE(drawn(s1), drawn(s3)) << "another seed draws another scene";
  EXPECT_GE(s1.bolts.size(), 3u);
  for (const auto& bolt : s1.bolts) {
    EXPECT_GE(bolt.height_m(), 0.030 - 1e-9);
    EXPECT_LE(bolt.height_m(), 0.060 + 1e-9);
    EXPECT_DOUBLE_EQ(bolt.p_bottom_base.z(), s1.table_height_m);
  }
}

TEST(SimScene, TheWideKnobsDrawTheirRangesAndTheDefaultsDrawNothingMore) {
  SceneRandomization wide;
  wide.min_fixture_length_m = 0.045, wide.max_fixture_length_m = 0.08;
  wide.min_fixture_width_m = 0.035, wide.max_fixture_width_m = 0.06;
  wide.min_fixture_height_m = 0.02, wide.max_fixture_height_m = 0.045;
  wide.head_down_share = 0.5, wide.stamped_share = 0.5;
  int head_down = 0, stamped = 0, bolts = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    const SimScene s = random_scene(wide, rng);
    EXPECT_GE(s.fixture.size_x_m, 0.045);
    EXPECT_LE(s.fixture.size_x_m, 0.08);
    EXPECT_LE(s.fixture.size_y_m, s.fixture.size_x_m);
    EXPECT_GE(s.fixture.size_z_m, 0.02);
    EXPECT_LT(s.fixture.hole_depth_m, s.fixture.size_z_m) << "a floor under the hole";
    for (const SimBolt& b : s.bolts) {
      ++bolts;
      head_down += b.head_down;
      stamped += b.stamped;
      // The bolt's frame: the shank's end at its origin, the head's top at +z.
      const Eigen::Isometry3d T = b.T_base_bolt();
      const Eigen::Vector3d shank_end = T.translation(), head_top = T * Eigen::Vector3d(0, 0, b.height_m());
      EXPECT_LT(((b.head_down ? shank_end : head_top) - b.top_centre_base()).norm(), 1e-12);
      EXPECT_NEAR((b.head_down ? head_top : shank_end).z(), s.table_height_m, 1e-12) << "standing on the table";
    }
  }
  EXPECT_GT(head_down, bolts / 4);
  EXPECT_LT(head_down, 3 * bolts / 4);
  EXPECT_GT(stamped, bolts / 4);
  EXPECT_LT(stamped, 3 * bolts / 4);
  // The teleoperation world's defaults: head up, stamped, the 60 x 45 x 30 mm block.
  std::mt19937 rng(9);
  const SimScene d = random_scene(SceneRandomization{}, rng);
  for (const SimBolt& b : d.bolts) EXPECT_TRUE(!b.head_down && b.stamped);
  EXPECT_EQ(d.fixture.size_z_m, 0.03);
  SceneRandomization bad;
  bad.head_down_share = 1.5;
  EXPECT_THROW(random_scene(bad, rng), std::invalid_argument);
}

TEST(SimScene, TheWiderWorldDrawsBoltSizesLengthsLookAlikesLightsAndTablesFromItsRanges) {
  SceneRandomization wide;
  wide.min_bolt_size_mm = 6, wide.max_bolt_size_mm = 16;
  wide.min_bolt_length_m = 0.02, wide.max_bolt_length_m = 0.08;
  wide.min_distractors = 3, wide.max_distractors = 4;
  wide.lookalike_share = 1.0;
  wide.max_extra_lights = 2;
  wide.min_table_contrast = 0.2, wide.max_table_contrast = 1.0;
  wide.min_table_gloss = 0.0, wide.max_table_gloss = 0.8;
  std::set<double> shank_radii;
  std::set<std::string> kinds;
  double shortest = 1, longest = 0;
  std::size_t most_lights = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    std::mt19937 rng(seed);
    const SimScene s = random_scene(wide, rng);
    for (const SimBolt& b : s.bolts) {
      shank_radii.insert(b.shank_radius_m);
      shortest = std::min(shortest, b.height_m());
      longest = std::max(longest, b.height_m());
      EXPECT_GT(b.head_width_m, 2 * b.shank_radius_m);
    }
    for (const SimDistractor& d : s.distractors) {
      kinds.insert(d.kind);
      if (d.shape == SimDistractor::Shape::kRing) {
        EXPECT_LT(d.hole_radius_m, 0.5 * d.size_m.x()) << d.kind;
      }
    }
    EXPECT_LE(s.extra_light_dirs.size(), 2u);
    EXPECT_EQ(s.extra_light_dirs.size(), s.extra_light_intensities.size());
    most_lights = std::max(most_lights, s.extra_light_dirs.size());
    EXPECT_GE(s.table_texture_contrast, 0.2);
    EXPECT_LE(s.table_gloss, 0.8);
  }
  EXPECT_EQ(shank_radii.size(), 6u) << "M6, M8, M10, M12, M14 and M16";
  EXPECT_GE(shortest, 0.02 - 1e-12);
  EXPECT_LE(longest, 0.08 + 1e-12);
  EXPECT_LT(shortest, 0.03) << "shorter than the default world's";
  EXPECT_GT(longest, 0.065) << "longer than the default world's";
  for (const char* k : {"nut", "washer", "short_cylinder", "bolt_size_box", "bolt_size_ball", "blue_object"})
    EXPECT_EQ(kinds.count(k), 1u) << k;
  EXPECT_EQ(most_lights, 2u);
  // The defaults draw none of it.
  std::mt19937 rng(9);
  const SimScene d = random_scene(SceneRandomization{}, rng);
  EXPECT_TRUE(d.extra_light_dirs.empty());
  EXPECT_EQ(d.table_texture_contrast, 1.0);
  EXPECT_EQ(d.table_gloss, 0.0);
  for (const SimDistractor& x : d.distractors) EXPECT_NE(x.shape, SimDistractor::Shape::kRing);
  for (const auto& [field, value] : {std::pair{"bolt sizes", 7}, std::pair{"bolt sizes", 18}}) {
    SceneRandomization bad;
    bad.max_bolt_size_mm = value;
    try {
      random_scene(bad, rng);
      ADD_FAILURE() << "M" << value << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  }
}

TEST(SimScene, TheWiderWorldDrawsHeadsThreadsAndFinishesAndSharesOfZeroOrOneDrawNothing) {
  SceneRandomization wide;
  wide.min_bolt_size_mm = 6, wide.max_bolt_size_mm = 16;
  wide.min_bolt_length_m = 0.02, wide.max_bolt_length_m = 0.08;
  wide.flange_share = 0.3, wide.socket_cap_share = 0.3, wide.threaded_share = 0.5, wide.finish_share = 0.5;
  std::map<constraints::BoltShape::Head, int> heads;
  std::set<SimBolt::Finish> finishes;
  int threaded = 0, bolts = 0;
  for (unsigned seed = 1; seed <= 40; ++seed) {
    std::mt19937 rng(seed);
    const SimScene s = random_scene(wide, rng);
    for (const SimBolt& b : s.bolts) {
      ++bolts;
      ++heads[b.head];
      finishes.insert(b.finish);
      EXPECT_GE(b.height_m(), 0.02 - 1e-12);
      EXPECT_LE(b.height_m(), 0.08 + 1e-12) << "the overall length kept whatever the head";
      const double d = 2 * b.shank_radius_m;
      if (b.head == constraints::BoltShape::Head::kSocketCap) {
        EXPECT_NEAR(b.head_width_m, 1.5 * d, 1e-12) << "ISO 4762";
        EXPECT_NEAR(b.head_height_m, d, 1e-12);
        EXPECT_FALSE(b.stamped);
      }
      if (b.thread_pitch_m > 0) {
        ++threaded;
        EXPECT_GE(b.thread_pitch_m, 0.001 - 1e-12);
        EXPECT_LE(b.thread_pitch_m, 0.002 + 1e-12);
        EXPECT_LT(b.thread_pitch_m, 0.3 * d) << "a coarse metric pitch is well under a third of d";
      }
      EXPECT_EQ(constraints::make_bolt(b.shape()).open_edge_count(), 0u) << "seed " << seed << ", bolt " << b.id;
    }
  }
  EXPECT_GT(heads[constraints::BoltShape::Head::kFlange], bolts / 6);
  EXPECT_GT(heads[constraints::BoltShape::Head::kSocketCap], bolts / 6);
  EXPECT_GT(heads[constraints::BoltShape::Head::kHex], bolts / 6);
  EXPECT_GT(threaded, bolts / 4);
  EXPECT_LT(threaded, 3 * bolts / 4);
  EXPECT_EQ(finishes.size(), 5u) << "steel and the four real finishes";
  // Shares of 0 or 1 draw no number: a seed's scene keeps its layout, so the teleoperation world
  // (all shares 0) is the scene it always was.
  SceneRandomization all_threaded;
  all_threaded.threaded_share = 1;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    std::mt19937 a(seed), b(seed);
    const SimScene plain = random_scene(SceneRandomization{}, a), with_threads = random_scene(all_threaded, b);
    ASSERT_EQ(plain.bolts.size(), with_threads.bolts.size());
    for (std::size_t i = 0; i < plain.bolts.size(); ++i) {
      EXPECT_EQ(plain.bolts[i].p_bottom_base, with_threads.bolts[i].p_bottom_base);
      EXPECT_EQ(plain.bolts[i].thread_pitch_m, 0.0);
      EXPECT_GT(with_threads.bolts[i].thread_pitch_m, 0.0);
      EXPECT_EQ(plain.bolts[i].head, constraints::BoltShape::Head::kHex);
      EXPECT_EQ(plain.bolts[i].finish, SimBolt::Finish::kSteel);
    }
  }
  SceneRandomization bad;
  bad.flange_share = 0.7, bad.socket_cap_share = 0.5;
  std::mt19937 rng(1);
  EXPECT_THROW(random_scene(bad, rng), std::invalid_argument);
}

TEST(SimScene, TheFixturesHoleHueAndGlossAreDrawnFromTheirRanges) {
  SceneRandomization wide;
  wide.min_fixture_hole_radius_m = 0.005, wide.max_fixture_hole_radius_m = 0.01;
  wide.min_fixture_hue_deg = 190, wide.max_fixture_hue_deg = 270;
  wide.min_fixture_gloss = 0.2, wide.max_fixture_gloss = 1.0;
  double least_hue = 360, most_hue = 0;
  for (unsigned seed = 1; seed <= 30; ++seed) {
    std::mt19937 rng(seed);
    const SimFixture f = random_scene(wide, rng).fixture;
    EXPECT_GE(f.hole_radius_m, 0.005);
    EXPECT_LE(f.hole_radius_m, 0.01);
    EXPECT_GE(f.gloss, 0.2);
    EXPECT_LE(f.gloss, 1.0);
    // Back to HSV: the hue drawn, the default paint's saturation and value kept.
    const double top = f.rgb.maxCoeff(), chroma = top - f.rgb.minCoeff();
    EXPECT_NEAR(top, 0.85, 1e-9);
    EXPECT_NEAR(chroma / top, 0.79 / 0.85, 1e-9);
    const double hue =
        60 * (top == f.rgb.z() ? (f.rgb.x() - f.rgb.y()) / chroma + 4 : (f.rgb.z() - f.rgb.x()) / chroma + 2);
    EXPECT_NEAR(f.hue_deg(), hue, 1e-9);
    EXPECT_GE(hue, 190 - 1e-6);
    EXPECT_LE(hue, 270 + 1e-6);
    least_hue = std::min(least_hue, hue);
    most_hue = std::max(most_hue, hue);
  }
  EXPECT_LT(least_hue, 210);
  EXPECT_GT(most_hue, 250);
  std::mt19937 rng(3);
  const SimFixture d = random_scene(SceneRandomization{}, rng).fixture;
  EXPECT_EQ(d.rgb, SimFixture{}.rgb) << "the defaults draw nothing";
  EXPECT_EQ(d.hole_radius_m, 0.0075);
  EXPECT_EQ(d.gloss, 1.0);
  wide.max_fixture_hole_radius_m = 0.02;
  EXPECT_THROW(random_scene(wide, rng), std::invalid_argument) << "no rim left";
}

// Seen from straight above, a washer's hole shows the table and its ring the steel: the ring
// mesh is closed, hollow and drawn.
TEST(SimScene, ANutOrAWasherIsARingWithAHoleThroughIt) {
  for (const int sides : {6, 0}) {
    SimScene scene;
    scene.fixture.p_bottom_base = Eigen::Vector3d(0.7, 0.2, 0.0);
    SimDistractor ring;
    ring.shape = SimDistractor::Shape::kRing;
    ring.kind = sides == 6 ? "nut" : "washer";
    ring.sides = sides;
    ring.size_m = Eigen::Vector3d(0.03, 0.03, 0.006);
    ring.hole_radius_m = 0.008;
    ring.metallic = true;
    ring.p_bottom_base = Eigen::Vector3d(0.5, 0.0, 0.0);
    scene.distractors.push_back(ring);
    StereoRigSpec rig;
    rig.width = 320, rig.height = 240;
    const auto dir = std::filesystem::temp_directory_path() /
                     ("vfix_test_sim_ring_" + std::to_string(sides) + "_" + std::to_string(::getpid()));
    SimStereoCamera camera(write_scene_mjcf(scene, rig.width, rig.height, rig.fovy_deg, dir.string()), rig);
    cv::Mat left, right;
    camera.render(look_at_from_above(ring.p_bottom_base, 0.15, 0.0, 0.0), &left, &right);
    // The optical axis goes through the hole's centre; 11 mm from it, through the ring.
    const cv::Vec3b hole = left.at<cv::Vec3b>(rig.height / 2, rig.width / 2);
    const double f = rig.calibration().left.K(0, 0);
    const int ring_px = static_cast<int>(std::lround(0.011 * f / (0.15 - 0.006)));
    const cv::Vec3b steel = left.at<cv::Vec3b>(rig.height / 2, rig.width / 2 + ring_px);
    // The table is tan (R well above B), the steel grey (B close to R).
    EXPECT_GT(hole[2] - hole[0], 20) << ring.kind << ": the table through the hole, BGR " << hole;
    EXPECT_LT(std::abs(steel[0] - steel[2]), 20) << ring.kind << ": steel on the ring, BGR " << steel;
  }
}

// From the side, the steel-grey pixels of each image row: a bolt on its head is wide at the
// bottom (its head) and narrow on top (its shank), head up the other way round.
std::vector<int> grey_widths_from_the_side(bool head_down, int* top_row, int* bottom_row) {
  SimScene scene;
  SimBolt b;
  b.id = 1;
  b.head_down = head_down;
  b.shank_radius_m = 0.005, b.head_width_m = 0.02, b.head_height_m = 0.01, b.shank_length_m = 0.04;
  b.p_bottom_base = Eigen::Vector3d(0.5, 0.0, 0.0);
  scene.bolts.push_back(b);
  scene.fixture.p_bottom_base = Eigen::Vector3d(0.7, 0.2, 0.0);
  StereoRigSpec rig;
  rig.width = 320;
  rig.height = 240;
  const auto dir = std::filesystem::temp_directory_path() /
                   ("vfix_test_sim_head_down_" + std::to_string(::getpid()) + (head_down ? "_down" : "_up"));
  SimStereoCamera camera(write_scene_mjcf(scene, rig.width, rig.height, rig.fovy_deg, dir.string()), rig);
  const Eigen::Vector3d middle = b.p_bottom_base + Eigen::Vector3d(0, 0, 0.5 * b.height_m());
  cv::Mat left, right;
  camera.render(look_at_from_above(middle, 0.25, 80.0 * M_PI / 180.0, 0.0), &left, &right);
  std::vector<int> widths(left.rows, 0);
  for (int y = 0; y < left.rows; ++y)
    for (int x = 0; x < left.cols; ++x) {
      const cv::Vec3b p = left.at<cv::Vec3b>(y, x);
      widths[y] += std::abs(p[0] - p[2]) < 20 && p[1] > 50;  // grey steel; the table is blue
    }
  *top_row = -1;
  for (int y = 0; y < left.rows; ++y)
    if (widths[y] > 0) {
      if (*top_row < 0) *top_row = y;
      *bottom_row = y;
    }
  return widths;
}

TEST(SimStereoCamera, ABoltOnItsHeadStandsOnItsHead) {
  for (bool head_down : {false, true}) {
    int top = 0, bottom = 0;
    const std::vector<int> w = grey_widths_from_the_side(head_down, &top, &bottom);
    ASSERT_GT(bottom - top, 40) << "the bolt in view";
    const int span = bottom - top, upper = w[top + span / 8], lower = w[bottom - span / 8];
    if (head_down)
      EXPECT_GT(lower, 1.5 * upper) << "the head below, the shank above: widths " << lower << " / " << upper;
    else
      EXPECT_GT(upper, 1.5 * lower) << "the head above: widths " << upper << " / " << lower;
  }
  SimScene scene;
  SimBolt b;
  b.head_down = true;
  scene.bolts.push_back(b);
  MjcfExtras physics;
  physics.dynamic_parts = true;
  const auto dir = std::filesystem::temp_directory_path() / ("vfix_test_sim_physics_" + std::to_string(::getpid()));
  EXPECT_THROW(write_scene_mjcf(scene, 320, 240, 40.0, dir.string(), physics), std::invalid_argument)
      << "the physics world's bolts stand head up";
}

// The POV-Ray scene's outermost transform (the last matrix it writes) applied to a base point.
Eigen::Vector3d in_povray_camera(const std::string& pov, const Eigen::Vector3d& p_base) {
  const std::size_t at = pov.rfind("matrix <");
  std::istringstream in(pov.substr(at + 8));
  double m[12];
  char comma;
  for (int i = 0; i < 12; ++i) {
    in >> m[i];
    if (i < 11) in >> comma;
  }
  return {p_base.x() * m[0] + p_base.y() * m[3] + p_base.z() * m[6] + m[9],
          p_base.x() * m[1] + p_base.y() * m[4] + p_base.z() * m[7] + m[10],
          p_base.x() * m[2] + p_base.y() * m[5] + p_base.z() * m[8] + m[11]};
}

TEST(PovrayScene, ItsCameraProjectsLikeTheRigsCalibration) {
  const Rendered& r = rendered();
  const std::string pov = povray_scene(r.scene, r.rig, r.T_base_camera);
  const auto calib = r.rig.calibration();
  // POV-Ray's image plane: right = width / f, up = height / f at z = 1, pixel centres at
  // half-integers from its top left corner, y up.
  const double f = calib.focal_px();
  std::ostringstream camera;
  camera.precision(9);
  camera << "right <" << r.rig.width / f << ", 0, 0> up <0, " << r.rig.height / f << ", 0>";
  EXPECT_NE(pov.find(camera.str()), std::string::npos) << pov.substr(0, 400);
  for (const Eigen::Vector3d& p_base : {r.scene.fixture.top_centre_base(), r.scene.bolts.front().top_centre_base()}) {
    const Eigen::Vector3d q = in_povray_camera(pov, p_base);
    double depth = 0;
    const Eigen::Vector2d expected = project(calib, r.T_base_camera, p_base, &depth);
    const double u = (q.x() / q.z()) * f + 0.5 * r.rig.width - 0.5, v = (-q.y() / q.z()) * f + 0.5 * r.rig.height - 0.5;
    EXPECT_NEAR(q.z(), depth, 1e-9);
    EXPECT_NEAR(u, expected.x(), 1e-6);
    EXPECT_NEAR(v, expected.y(), 1e-6);
  }
}

TEST(PovrayScene, NutsAndWashersAreRingsWithTheirHoleAndExtraLightsAreLights) {
  const Rendered& r = rendered();
  SimScene scene = r.scene;
  scene.distractors.clear();
  for (const int sides : {6, 0}) {
    SimDistractor d;
    d.shape = SimDistractor::Shape::kRing;
    d.sides = sides;
    d.size_m = Eigen::Vector3d(0.02, 0.02, 0.005);
    d.hole_radius_m = 0.0051;
    d.metallic = true;
    scene.distractors.push_back(d);
  }
  scene.extra_light_dirs = {Eigen::Vector3d(0.3, 0.2, -1.0), Eigen::Vector3d(-0.5, 0.1, -0.6)};
  scene.extra_light_intensities = {0.4, 0.3};
  SimScene plain = r.scene;
  plain.distractors.clear();
  const std::string pov = povray_scene(scene, r.rig, r.T_base_camera),
                    without = povray_scene(plain, r.rig, r.T_base_camera);
  // What the rings and lights add to the scene without them.
  const auto added = [&](const std::string& what) {
    const auto count = [&what](const std::string& text) {
      long n = 0;
      for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
      return n;
    };
    return count(pov) - count(without);
  };
  EXPECT_EQ(added(", 0.0051 }"), 2) << "both rings have their hole\n" << pov;
  EXPECT_EQ(added("rotate <0, 0, 120>"), 1) << "the nut's third slab across flats";
  EXPECT_EQ(added("light_source"), 2) << "the two extra lights";
  EXPECT_EQ(added("metallic"), 2) << "bare steel";
}

TEST(PovrayScene, WhereInstalledPovrayRendersTheBlueFixtureWhereItProjects) {
  if (std::system("command -v povray > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "no povray on PATH (the validation renderer; Debian: apt install povray)";
  const Rendered& r = rendered();
  StereoRigSpec small = r.rig;
  small.width = 160;
  small.height = 120;
  PovrayStereoCamera camera(
      r.scene, small,
      (std::filesystem::temp_directory_path() / ("vfix_test_povray_" + std::to_string(::getpid()))).string());
  cv::Mat left, right;
  camera.render(r.T_base_camera, &left, &right);
  ASSERT_EQ(left.size(), cv::Size(160, 120));
  double z = 0;
  const Eigen::Vector2d uv = project(small.calibration(), r.T_base_camera,
                                     r.scene.fixture.top_centre_base() + Eigen::Vector3d(0.012, 0, 0), &z);
  const cv::Vec3b bgr = left.at<cv::Vec3b>(static_cast<int>(uv.y()), static_cast<int>(uv.x()));
  EXPECT_GT(bgr[0], bgr[2] + 40) << "blue over red at the fixture's top face";
  // The right camera sits +x of the left one: the same point lies f B / z further left in it.
  const double u_right = uv.x() - small.calibration().focal_px() * small.baseline_m / z;
  const cv::Vec3b in_right = right.at<cv::Vec3b>(static_cast<int>(uv.y()), static_cast<int>(u_right));
  EXPECT_GT(in_right[0], in_right[2] + 40) << "the fixture at its disparity in the right image";
}

TEST(SimScene, LookAtPutsTheTargetOnTheOpticalAxis) {
  const Eigen::Vector3d target(0.5, 0.1, 0.02);
  const Eigen::Isometry3d T = look_at_from_above(target, 0.4, 0.5, 1.0);
  const Eigen::Vector3d p = T.inverse() * target;
  EXPECT_NEAR(p.x(), 0.0, 1e-12);
  EXPECT_NEAR(p.y(), 0.0, 1e-12);
  EXPECT_NEAR(p.z(), 0.4, 1e-12);
  EXPECT_NEAR(T.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR(T.translation().z() - target.z(), 0.4 * std::cos(0.5), 1e-12) << "tilted 0.5 rad from vertical";
}

}  // namespace
}  // namespace vfix::sim
