// Tracking over frames: confirmation, smoothing against jumps, drops, and the eye-in-hand rule
// that a part the camera could not see is not missed. The self filter of the detector.
#include <gtest/gtest.h>

#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/part_tracker.hpp"

namespace vfix::perception {
namespace {

using Eigen::Vector3d;

Detection bolt_at(const Vector3d& p) {
  Detection d;
  d.class_name = "bolt";
  d.p_base = p;
  return d;
}

TEST(PartTracker, ConfirmsAfterTwoFramesKeepsTheIdAndDropsAfterThreeMisses) {
  PartTracker tracker;
  const Vector3d p(0.5, 0.0, 0.05);
  const int id = tracker.update({bolt_at(p)}).front();
  EXPECT_TRUE(tracker.confirmed_parts(0.0).parts.empty());
  EXPECT_EQ(tracker.update({bolt_at(p + Vector3d(0.001, 0, 0))}).front(), id);
  ASSERT_EQ(tracker.confirmed_parts(0.1).parts.size(), 1u);
  // Noise is smoothed (half way), a move beyond the jump distance is taken at once.
  EXPECT_NEAR(tracker.tracks().front().p_base.x(), 0.5005, 1e-9);
  tracker.update({bolt_at(p + Vector3d(0.010, 0, 0))});
  EXPECT_NEAR(tracker.tracks().front().p_base.x(), 0.510, 1e-9);
  tracker.update({});
  tracker.update({});
  EXPECT_EQ(tracker.tracks().size(), 1u);
  tracker.update({});
  EXPECT_TRUE(tracker.tracks().empty());
}

TEST(PartTracker, APartTheCameraCouldNotSeeIsKeptNotMissed) {
  PartTracker tracker;
  const Vector3d hidden(0.5, 0.0, 0.05), seen(0.6, 0.0, 0.05);
  tracker.update({bolt_at(hidden), bolt_at(seen)});
  tracker.update({bolt_at(hidden), bolt_at(seen)});
  const auto visible = [&](const Track& t) { return (t.p_base - hidden).norm() > 0.01; };
  for (int i = 0; i < 10; ++i) tracker.update({}, visible);
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_NEAR((tracker.tracks().front().p_base - hidden).norm(), 0.0, 1e-12);
}

StereoCalibration pinhole(int w, int h, double f) {
  StereoCalibration c;
  for (CameraInfo* cam : {&c.left, &c.right}) {
    cam->image_size = cv::Size(w, h);
    cam->K = cv::Matx33d(f, 0, 0.5 * (w - 1), 0, f, 0.5 * (h - 1), 0, 0, 1);
    cam->distortion_model = "plumb_bob";
    cam->D.assign(5, 0.0);
    cam->R = cv::Matx33d::eye();
    cam->P = cv::Matx34d(f, 0, 0.5 * (w - 1), 0, 0, f, 0.5 * (h - 1), 0, 0, 0, 1, 0);
  }
  c.right.P(0, 3) = -f * 0.06;
  c.R_right_left = cv::Matx33d::eye();
  c.T_right_left_m = cv::Vec3d(-0.06, 0, 0);
  return c;
}

TEST(SelfFilter, PartsBehindTheGripperOrOutsideTheImageAreNotExpected) {
  DetectorConfig cfg;
  // A box in the lower middle of the view, 0.15-0.25 m in front of the camera.
  cfg.self_filter_min_camera_m = Vector3d(-0.03, 0.02, 0.15);
  cfg.self_filter_max_camera_m = Vector3d(0.03, 0.08, 0.25);
  PartDetector detector(pinhole(640, 480, 600), cfg);
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();                  // results in the camera frame
  EXPECT_TRUE(detector.expects_to_see(Vector3d(0.0, -0.05, 0.4), T));         // above the box
  EXPECT_TRUE(detector.expects_to_see(Vector3d(0.0, 0.0, 0.4), T));           // just above it...
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.0, 0.0, 0.4), T, 0.04));    // ...but not all of a part 4 cm wide
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.0, -0.15, 0.4), T, 0.04));  // nor one that reaches past the top edge
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.0, 0.08, 0.4), T));         // behind it
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.5, 0.0, 0.4), T));          // beyond the image's right edge
  // 90 px of disparity at 0.4 m: at 60 px from the left image's left edge the right camera does not
  // see it (the detector drops such a head), at 150 px it does.
  EXPECT_FALSE(detector.expects_to_see(Vector3d((60 - 319.5) * 0.4 / 600, -0.05, 0.4), T));
  EXPECT_TRUE(detector.expects_to_see(Vector3d((150 - 319.5) * 0.4 / 600, -0.05, 0.4), T));
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.0, 0.0, 1.5), T));   // beyond the depth range
  EXPECT_FALSE(detector.expects_to_see(Vector3d(0.0, 0.0, -0.4), T));  // behind the camera
}

TEST(SelfFilter, TaskFileBoxIsParsedAndBadOnesAreNamed) {
  const DetectorConfig c = parse_detector_config(
      "perception:\n  self_filter_camera_m: {min: [-0.05, 0.0, 0.1], max: [0.05, 0.1, 0.3]}\n", "t.yaml");
  ASSERT_TRUE(c.has_self_filter());
  EXPECT_DOUBLE_EQ(c.self_filter_max_camera_m.z(), 0.3);
  EXPECT_FALSE(DetectorConfig{}.has_self_filter());
  try {
    parse_detector_config("perception:\n  self_filter_camera_m: {min: [0, 0, 0.3], max: [0.05, 0.1, 0.1]}\n", "t.yaml");
    FAIL() << "min > max accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("t.yaml:2: perception.self_filter_camera_m"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_detector_config("perception:\n  self_filter_camera_m: {min: [0, 0], max: [1, 1, 1]}\n", "t.yaml"),
               std::runtime_error);
}

}  // namespace
}  // namespace vfix::perception
