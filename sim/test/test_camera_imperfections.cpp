#include "vfix/sim/camera_imperfections.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <stdexcept>

#include "vfix/sim/stereo_camera.hpp"

namespace {

using vfix::sim::CameraImperfectionRanges;
using vfix::sim::CameraImperfections;

TEST(CameraImperfections, RangesThatCannotBeDrawnAreRefusedByName) {
  const auto refused = [](CameraImperfectionRanges r, const char* word) {
    try {
      r.validate();
      ADD_FAILURE() << "accepted; expected an error naming " << word;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(word), std::string::npos) << e.what();
    }
  };
  CameraImperfectionRanges r;
  r.blur_sigma_px[0] = 2, r.blur_sigma_px[1] = 1;
  refused(r, "blur");
  r = {};
  r.noise_sd[0] = -1;
  refused(r, "noise");
  r = {};
  r.jpeg_quality[0] = 0, r.jpeg_quality[1] = 50;
  refused(r, "JPEG");
  r = {};
  r.jpeg_quality[0] = 90, r.jpeg_quality[1] = 101;
  refused(r, "JPEG");
  r = {};
  r.stereo_error_px = std::nan("");
  refused(r, "stereo error");
  EXPECT_NO_THROW(CameraImperfectionRanges{}.validate());
}

TEST(CameraImperfections, DrawsWithinItsRangesAndNothingFromEmptyOnes) {
  std::mt19937 rng(3);
  const CameraImperfections none = CameraImperfectionRanges{}.draw(rng, 1300);
  EXPECT_EQ(none.blur_sigma_px, 0);
  EXPECT_EQ(none.noise_sd, 0);
  EXPECT_EQ(none.jpeg_quality, 0);
  EXPECT_TRUE(none.T_calibrated_right_true_right.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(none.T_stated_true_left.isApprox(Eigen::Isometry3d::Identity()));
  CameraImperfectionRanges r;
  r.blur_sigma_px[0] = 0.5, r.blur_sigma_px[1] = 1.0;
  r.noise_sd[0] = 1, r.noise_sd[1] = 3;
  r.jpeg_quality[0] = 80, r.jpeg_quality[1] = 95;
  r.stereo_error_px = 0.2;
  r.pose_error_m = 0.001, r.pose_error_rad = 0.001;
  for (int i = 0; i < 50; ++i) {
    const CameraImperfections c = r.draw(rng, 1300);
    EXPECT_GE(c.blur_sigma_px, 0.5);
    EXPECT_LE(c.blur_sigma_px, 1.0);
    EXPECT_GE(c.noise_sd, 1);
    EXPECT_LE(c.noise_sd, 3);
    EXPECT_GE(c.jpeg_quality, 80);
    EXPECT_LE(c.jpeg_quality, 95);
    // At most 0.2 px at the image centre: 0.2 / f rad.
    EXPECT_LE(Eigen::AngleAxisd(c.T_calibrated_right_true_right.linear()).angle() * 1300, 0.2 + 1e-9);
    EXPECT_LE(c.T_stated_true_left.translation().norm(), 0.001 + 1e-12);
    EXPECT_LE(Eigen::AngleAxisd(c.T_stated_true_left.linear()).angle(), 0.001 + 1e-12);
  }
}

TEST(CameraImperfections, NoiseHasTheDrawnSpreadBlurSmoothsAndJpegChangesPixels) {
  std::mt19937 rng(5);
  CameraImperfections c;
  c.noise_sd = 4.0;
  cv::Mat grey(200, 200, CV_8UC3, cv::Scalar(128, 128, 128));
  vfix::sim::degrade_image(c, rng, &grey);
  cv::Scalar mean, sd;
  cv::meanStdDev(grey.reshape(1), mean, sd);
  EXPECT_NEAR(mean[0], 128.0, 0.2);
  EXPECT_NEAR(sd[0], 4.0, 0.2);

  cv::Mat checker(64, 64, CV_8UC1);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) checker.at<uchar>(y, x) = ((x + y) % 2) ? 255 : 0;
  cv::Mat blurred = checker.clone();
  CameraImperfections b;
  b.blur_sigma_px = 1.0;
  vfix::sim::degrade_image(b, rng, &blurred);
  cv::meanStdDev(blurred, mean, sd);
  EXPECT_LT(sd[0], 0.1 * 127.5) << "a one-pixel checkerboard mostly averaged away";

  cv::Mat ramp(64, 64, CV_8UC3);
  cv::randu(ramp, 0, 255);
  cv::Mat compressed = ramp.clone();
  CameraImperfections j;
  j.jpeg_quality = 30;
  vfix::sim::degrade_image(j, rng, &compressed);
  ASSERT_EQ(compressed.size(), ramp.size());
  ASSERT_EQ(compressed.type(), ramp.type());
  EXPECT_GT(cv::norm(compressed, ramp, cv::NORM_L1) / ramp.total(), 10.0);
}

TEST(CameraImperfections, ARigWithoutAnErrorPutsTheRightCameraOnTheBaseline) {
  vfix::sim::StereoRigSpec rig;
  EXPECT_TRUE(rig.T_left_right().isApprox(Eigen::Isometry3d(Eigen::Translation3d(rig.baseline_m, 0, 0))));
  rig.T_calibrated_right_true_right.linear() = Eigen::AngleAxisd(0.001, Eigen::Vector3d::UnitY()).toRotationMatrix();
  EXPECT_NEAR(Eigen::AngleAxisd(rig.T_left_right().linear()).angle(), 0.001, 1e-12);
  EXPECT_NEAR(rig.T_left_right().translation().x(), rig.baseline_m, 1e-12);
}

}  // namespace
