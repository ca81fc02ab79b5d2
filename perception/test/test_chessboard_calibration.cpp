#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "test_files.hpp"
#include "vfix/perception/chessboard_calibration.hpp"
#include "vfix/perception/stereo_rectifier.hpp"

namespace vfix::perception {
namespace {

// opencv-doc's 13 chessboard pairs (no pair 10), 640x480, 9x6 inner corners.
std::string opencv_pairs_csv() {
  std::ostringstream csv;
  csv << "left,right\n";
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char l[16], r[16];
    std::snprintf(l, sizeof l, "left%02d.jpg", i);
    std::snprintf(r, sizeof r, "right%02d.jpg", i);
    csv << VFIX_OPENCV_DATA << "/" << l << "," << VFIX_OPENCV_DATA << "/" << r << "\n";
  }
  return test::write_temp_file("opencv_pairs.csv", csv.str());
}

// The reference: OpenCV's stereo_calib sample on these pairs reaches rms 0.634 px and
// average epipolar error 0.445 px on this machine. vfix must match or beat both.
TEST(ChessboardCalibration, BeatsOpenCvsSampleOnItsOwnPairs) {
  const auto pairs = read_pairs_csv(opencv_pairs_csv());
  ASSERT_EQ(pairs.size(), 13u);
  const StereoCalibrationReport r = calibrate_stereo(pairs, cv::Size(9, 6), 0.025);
  EXPECT_EQ(r.pairs_used, 13);
  EXPECT_TRUE(r.rejected.empty());
  EXPECT_LE(r.rms_px, 0.634);
  EXPECT_LE(r.epipolar_px, 0.445);
  RecordProperty("rms_px", std::to_string(r.rms_px));
  RecordProperty("epipolar_px", std::to_string(r.epipolar_px));
  EXPECT_NO_THROW(r.calibration.validate("calibration"));
  EXPECT_GT(r.calibration.baseline_m(), 0.0);
}

TEST(ChessboardCalibration, RectifiedCornersShareTheirRows) {
  const auto pairs = read_pairs_csv(opencv_pairs_csv());
  const StereoCalibrationReport r = calibrate_stereo(pairs, cv::Size(9, 6), 0.025);
  const StereoRectifier rectifier(r.calibration);
  EXPECT_FALSE(rectifier.passthrough());
  double sum = 0.0;
  int n = 0;
  for (const auto& pair : pairs) {
    cv::Mat l = cv::imread(pair.left_path, cv::IMREAD_GRAYSCALE),
            rr = cv::imread(pair.right_path, cv::IMREAD_GRAYSCALE);
    cv::Mat lr, rrr;
    rectifier.rectify(l, rr, &lr, &rrr);
    std::vector<cv::Point2f> cl, cr;
    if (!cv::findChessboardCorners(lr, cv::Size(9, 6), cl) || !cv::findChessboardCorners(rrr, cv::Size(9, 6), cr))
      continue;
    cv::cornerSubPix(lr, cl, cv::Size(11, 11), cv::Size(-1, -1),
                     {cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01});
    cv::cornerSubPix(rrr, cr, cv::Size(11, 11), cv::Size(-1, -1),
                     {cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01});
    for (std::size_t i = 0; i < cl.size(); ++i) {
      sum += std::abs(cl[i].y - cr[i].y);
      ++n;
      EXPECT_GT(cl[i].x, cr[i].x) << "positive disparity";
    }
  }
  ASSERT_GT(n, 9 * 6 * 8);
  EXPECT_LT(sum / n, 0.5) << "mean vertical offset of matched corners after rectification [px]";
}

TEST(ChessboardCalibration, ErrorsNameTheFile) {
  const std::string csv =
      test::write_temp_file("missing_pairs.csv", "left,right\n/nonexistent/l.png,/nonexistent/r.png\n");
  try {
    calibrate_stereo(read_pairs_csv(csv), cv::Size(9, 6), 0.025);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/l.png"), std::string::npos) << e.what();
  }
  EXPECT_THROW(read_pairs_csv(test::write_temp_file("bad_header.csv", "l,r\na,b\n")), std::runtime_error);
  EXPECT_THROW(read_pairs_csv(test::write_temp_file("three.csv", "left,right\na,b,c\n")), std::runtime_error);
}

}  // namespace
}  // namespace vfix::perception
