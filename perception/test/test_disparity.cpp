#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vfix/perception/disparity.hpp"

namespace vfix::perception {
namespace {

// A random texture seen by both cameras: left(x) = S(x), right(x) = S(x + d), so every left pixel
// at x >= d matches right pixel x - d (disparity d).
void shifted_pair(int d, cv::Mat* left, cv::Mat* right) {
  cv::Mat scene(240, 320 + d, CV_8U);
  cv::RNG rng(7);
  rng.fill(scene, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(scene, scene, cv::Size(3, 3), 0.8);
  *left = scene.colRange(0, 320).clone();
  *right = scene.colRange(d, 320 + d).clone();
}

TEST(Disparity, RecoversAConstantShiftIncludingTheLeftBorder) {
  cv::Mat left, right;
  shifted_pair(20, &left, &right);
  DisparityConfig c;
  c.num_disparities = 64;
  DisparityMatcher m(c);
  const cv::Mat d = m.compute(left, right);
  ASSERT_EQ(d.type(), CV_32F);
  int valid = 0, near_border = 0, good = 0;
  for (int y = 10; y < d.rows - 10; ++y)
    for (int x = 20; x < d.cols - 10; ++x) {
      const float v = d.at<float>(y, x);
      if (!std::isfinite(v)) continue;
      ++valid;
      good += std::abs(v - 20.0f) < 0.5f;
      near_border += x < 64;
    }
  EXPECT_GT(good, 0.97 * valid);
  EXPECT_GT(near_border, 0.5 * (64 - 20) * (d.rows - 20)) << "columns left of num_disparities get values";
}

TEST(Disparity, ScoresCountBadPixelsAndDensity) {
  cv::Mat gt(1, 5, CV_8U), d(1, 5, CV_32F);
  gt.at<uchar>(0) = 0;  // unknown
  gt.at<uchar>(1) = 10;
  gt.at<uchar>(2) = 10;
  gt.at<uchar>(3) = 10;
  gt.at<uchar>(4) = 10;
  d.at<float>(0) = 3;
  d.at<float>(1) = 10.5f;                                    // good
  d.at<float>(2) = 11.5f;                                    // bad1 only
  d.at<float>(3) = 13.0f;                                    // bad1 and bad2
  d.at<float>(4) = std::numeric_limits<float>::quiet_NaN();  // no estimate
  const DisparityScores s = score_disparity(d, gt, 1.0);
  EXPECT_EQ(s.ground_truth_pixels, 4);
  EXPECT_EQ(s.estimated_pixels, 3);
  EXPECT_NEAR(s.bad1_percent, 200.0 / 3.0, 1e-9);
  EXPECT_NEAR(s.bad2_percent, 100.0 / 3.0, 1e-9);
  EXPECT_NEAR(s.density_percent, 75.0, 1e-9);
}

TEST(Disparity, BadConfigsAreRejected) {
  DisparityConfig c;
  c.num_disparities = 100;
  EXPECT_THROW(DisparityMatcher{c}, std::invalid_argument);
  c = DisparityConfig{};
  c.block_size = 4;
  EXPECT_THROW(DisparityMatcher{c}, std::invalid_argument);
  EXPECT_THROW(parse_stereo_algorithm("census"), std::invalid_argument);
}

// OpenCV 4.6's SGBM aborts the program (an assertion in a destructor) on an image no wider than
// its disparity range: the matcher returns no disparity there instead (measured: width 64 with
// 64 disparities aborts, 65 works).
TEST(Disparity, ANarrowRegionGivesNoDisparityInsteadOfAborting) {
  DisparityConfig c;
  c.num_disparities = 64;
  c.pad_left_border = false;
  DisparityMatcher matcher(c);
  cv::Mat left(50, 40, CV_8U), right(50, 40, CV_8U);
  cv::randu(left, 0, 255);
  cv::randu(right, 0, 255);
  const cv::Mat d = matcher.compute(left, right);
  ASSERT_EQ(d.size(), left.size());
  EXPECT_EQ(cv::countNonZero(d == d), 0) << "all NaN";
  cv::Mat wide(50, 200, CV_8U);
  cv::randu(wide, 0, 255);
  EXPECT_EQ(matcher.compute(wide, wide).cols, 200);
}

// Real data: Middlebury's Aloe pair (opencv-doc). The reference, measured on this machine:
// OpenCV SGBM_3WAY (block 5, 224 disparities) bad2 2.8 % at 72 % density. vfix's default must beat
// it on both figures, and beat the same matcher with OpenCV's stereo_match sample parameters run
// here on the same images.
TEST(Disparity, DefaultMatcherBeatsSgbm3WayOnAloe) {
  const std::string dir = VFIX_OPENCV_DATA;
  const cv::Mat left = cv::imread(dir + "/aloeL.jpg"), right = cv::imread(dir + "/aloeR.jpg");
  const cv::Mat gt = cv::imread(dir + "/aloeGT.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(left.empty() || right.empty() || gt.empty()) << "opencv-doc's Aloe images are missing from " << dir;

  DisparityMatcher vfix_default{DisparityConfig{}};
  const DisparityScores ours = score_disparity(vfix_default.compute(left, right), gt, 1.0);

  const int cn = 3, bs = 5;
  auto sample = cv::StereoSGBM::create(0, 224, bs, 8 * cn * bs * bs, 32 * cn * bs * bs, 1, 63, 10, 100, 32,
                                       cv::StereoSGBM::MODE_SGBM_3WAY);
  cv::Mat d16, base;
  sample->compute(left, right, d16);
  d16.convertTo(base, CV_32F, 1.0 / 16);
  base.setTo(std::numeric_limits<float>::quiet_NaN(), d16 < 0);
  const DisparityScores baseline = score_disparity(base, gt, 1.0);

  RecordProperty("vfix_bad2", std::to_string(ours.bad2_percent));
  RecordProperty("vfix_density", std::to_string(ours.density_percent));
  EXPECT_LE(ours.bad2_percent, 2.8);
  EXPECT_GE(ours.density_percent, 72.0);
  EXPECT_LT(ours.bad2_percent, baseline.bad2_percent);
  EXPECT_GT(ours.density_percent, baseline.density_percent);
  EXPECT_LT(ours.bad1_percent, baseline.bad1_percent);
}

}  // namespace
}  // namespace vfix::perception
