// The colour-marked fixture on a bundled rendered frame: whole, and cut off by the image's edge
// (the frame cropped on its right or bottom side, which keeps the rectified geometry); with the
// task stating its size, stating a wrong height, or stating nothing.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "colour_blob.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/part_detector.hpp"

namespace vfix::perception {
namespace {

using Eigen::Vector3d;

struct Frame {
  Dataset dataset;
  cv::Mat left, right;
  Eigen::Isometry3d T_base_camera;
  Vector3d fixture_base;
};

Frame first_frame(const std::string& name) {
  Frame f;
  f.dataset = load_dataset(std::string(VFIX_DATA_DIR) + "/datasets/" + name);
  f.left = cv::imread(f.dataset.frames[0].left_path, cv::IMREAD_COLOR);
  f.right = cv::imread(f.dataset.frames[0].right_path, cv::IMREAD_COLOR);
  f.T_base_camera = *f.dataset.frames[0].T_base_camera;
  for (const auto& g : f.dataset.ground_truth)
    if (g.class_name == "fixture" && g.stamp_s == f.dataset.frames[0].stamp_s) f.fixture_base = g.p_base;
  return f;
}

// table_a's block, as a task would state it.
DetectorConfig stating_size(double height_m = 0.03) {
  DetectorConfig c;
  c.fixture_height_m = height_m;
  c.fixture_length_m = 0.06;
  c.fixture_width_m = 0.045;
  return c;
}

// The fixture detections of the frame with both images cut to `size` (from the top left corner).
std::vector<Detection> fixtures_in(const Frame& f, const cv::Size& size,
                                   const DetectorConfig& config = stating_size()) {
  StereoCalibration calibration = f.dataset.calibration;
  calibration.left.image_size = calibration.right.image_size = size;
  PartDetector detector(calibration, config);
  const cv::Rect crop(cv::Point(0, 0), size);
  std::vector<Detection> out;
  for (const Detection& d : detector.detect(f.left(crop).clone(), f.right(crop).clone(), f.T_base_camera).detections)
    if (d.class_name == "fixture") out.push_back(d);
  return out;
}

cv::Point2d pixel_of(const Frame& f, const Vector3d& p_base) {
  const Vector3d p = f.T_base_camera.inverse() * p_base;
  const auto& P = f.dataset.calibration.left.P;
  return {P(0, 0) * p.x() / p.z() + P(0, 2), P(1, 1) * p.y() / p.z() + P(1, 2)};
}

TEST(ColourPart, AWholeFixtureGetsItsTopCentreAndAnUprightPose) {
  const Frame f = first_frame("table_a");
  const auto found = fixtures_in(f, f.left.size());
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].p_base - f.fixture_base).norm(), 0.001);
  ASSERT_TRUE(found[0].T_base_part);
  const Eigen::Isometry3d& T = *found[0].T_base_part;
  EXPECT_GT(T.linear().col(2).z(), std::cos(2.0 * M_PI / 180.0));  // the table is level in table_a
  const Vector3d top_in_part = T.inverse() * found[0].p_base;      // the top centre, on the part's axis
  EXPECT_LT(top_in_part.head<2>().norm(), 1e-9);
  EXPECT_NEAR(top_in_part.z(), 0.03, 0.0015) << "the height stereo measures";
  EXPECT_EQ(found[0].mesh, nullptr);  // no model for the fixture in the default task
}

TEST(ColourPart, AWrongOrMissingSizeInTheTaskIsMeasured) {
  const Frame f = first_frame("table_a");
  const Eigen::Isometry3d stated = *fixtures_in(f, f.left.size()).at(0).T_base_part;
  for (const DetectorConfig& config : {stating_size(0.024), stating_size(0.036), DetectorConfig{}}) {
    const auto found = fixtures_in(f, f.left.size(), config);
    ASSERT_EQ(found.size(), 1u);
    EXPECT_LT((found[0].p_base - f.fixture_base).norm(), 0.0015)
        << "stated height " << config.fixture_height_m.value_or(0) << " m, the block's 0.03 m";
    ASSERT_TRUE(found[0].T_base_part) << "a whole footprint gives the pose, with or without a stated size";
    EXPECT_GT(std::abs(found[0].T_base_part->linear().col(0).dot(stated.linear().col(0))),
              std::cos(3.0 * M_PI / 180.0));
  }
}

TEST(ColourPart, AStatedHeightStandsWhereStereoMeasuresSomethingElse) {
  const Frame f = first_frame("table_a");
  DetectorConfig far_off = stating_size(0.06);  // beyond the tolerance: the measurement is not of this block
  far_off.fixture_height_tolerance_m = 0.01;
  const auto found = fixtures_in(f, f.left.size(), far_off);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_NEAR(f.fixture_base.z() + 0.03, found[0].p_base.z(), 0.001) << "the stated 0.06 m, not the measured 0.03";
}

TEST(ColourPart, AFixtureCutByTheImagesEdgeIsCompletedFromItsKnownSize) {
  const Frame f = first_frame("table_a");
  const Eigen::Isometry3d whole = *fixtures_in(f, f.left.size()).at(0).T_base_part;
  const cv::Point2d centre = pixel_of(f, f.fixture_base);
  // About a third, then half of the fixture's image cut off on the right, then at the bottom.
  const double half_px =
      0.5 * f.dataset.calibration.focal_px() * 0.045 / (f.T_base_camera.inverse() * f.fixture_base).z();
  const std::vector<cv::Size> crops{{static_cast<int>(centre.x + 0.4 * half_px), f.left.rows},
                                    {static_cast<int>(centre.x), f.left.rows},
                                    {f.left.cols, static_cast<int>(centre.y + 0.4 * half_px)}};
  for (const cv::Size& size : crops) {
    const auto found = fixtures_in(f, size);
    ASSERT_EQ(found.size(), 1u) << "cropped to " << size;
    EXPECT_LT((found[0].p_base - f.fixture_base).norm(), 0.003) << "cropped to " << size;
    ASSERT_TRUE(found[0].T_base_part);
    // The same long side as in the whole view (a rectangle's yaw is defined up to half a turn).
    EXPECT_GT(std::abs(found[0].T_base_part->linear().col(0).dot(whole.linear().col(0))), std::cos(3.0 * M_PI / 180.0))
        << "cropped to " << size;
  }
}

TEST(ColourBlob, AWashedOutHighlightJoinsTheBlobItTouchesAndNothingElse) {
  // A blue block whose upper left corner a highlight washes out to pale blue, and a pale blue
  // patch elsewhere on its own, on a grey table.
  cv::Mat image(240, 320, CV_8UC3, cv::Scalar(120, 122, 118));
  cv::rectangle(image, cv::Rect(100, 60, 120, 90), cv::Scalar(200, 50, 12), cv::FILLED);   // BGR: saturated blue
  cv::rectangle(image, cv::Rect(100, 60, 50, 40), cv::Scalar(250, 190, 150), cv::FILLED);  // the highlight
  cv::rectangle(image, cv::Rect(20, 180, 40, 30), cv::Scalar(250, 190, 150), cv::FILLED);  // pale blue, alone
  const auto blob = find_colour_blob(image, DetectorConfig{});
  ASSERT_TRUE(blob);
  EXPECT_EQ(blob->box, cv::Rect(100, 60, 120, 90)) << "the whole block, its highlight included";
  EXPECT_EQ(blob->mask.at<uchar>(195, 40), 0) << "a faint patch alone is no blob";
  DetectorConfig strict;
  strict.saturation_min_touching = strict.saturation_min;
  const auto cut = find_colour_blob(image, strict);
  ASSERT_TRUE(cut);
  EXPECT_LT(cut->area_px, blob->area_px) << "without the hysteresis the highlight is cut out";
}

// A BGR colour from OpenCV's HSV (hue 0-180).
cv::Scalar bgr_of_hsv(int hue, int saturation, int value) {
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue, saturation, value)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b p = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(p[0], p[1], p[2]);
}

TEST(ColourBlob, ABrightFaceWhoseHueSlidOutOfTheBandJoinsTheBlobItTouchesAndNothingElse) {
  // A block whose side shows the band's hue and whose top, clipped bright, has turned cyan; a cyan
  // patch of the same hue elsewhere on its own. Then a red block across the hue circle's end.
  for (const auto& [band_lo, band_hi, side_hue, top_hue] :
       std::vector<std::array<int, 4>>{{100, 130, 112, 92}, {0, 10, 4, 174}}) {
    cv::Mat image(240, 320, CV_8UC3, cv::Scalar(120, 122, 118));
    cv::rectangle(image, cv::Rect(100, 60, 120, 60), bgr_of_hsv(top_hue, 200, 255), cv::FILLED);
    cv::rectangle(image, cv::Rect(100, 120, 120, 30), bgr_of_hsv(side_hue, 220, 150), cv::FILLED);
    cv::rectangle(image, cv::Rect(20, 180, 40, 30), bgr_of_hsv(top_hue, 200, 255), cv::FILLED);
    DetectorConfig config;
    config.hue_min = band_lo;
    config.hue_max = band_hi;
    const auto blob = find_colour_blob(image, config);
    ASSERT_TRUE(blob) << "band " << band_lo << "-" << band_hi;
    EXPECT_EQ(blob->box, cv::Rect(100, 60, 120, 90)) << "the top joins the side; band " << band_lo;
    EXPECT_EQ(blob->mask.at<uchar>(195, 40), 0) << "a patch of the slid hue alone is no blob; band " << band_lo;
    config.hue_margin_touching = 0;
    const auto cut = find_colour_blob(image, config);
    ASSERT_TRUE(cut);
    EXPECT_EQ(cut->box, cv::Rect(100, 120, 120, 30)) << "without the hue's hysteresis only the side; band " << band_lo;
  }
}

TEST(ColourBlob, ItsOutlineIsMatchedInTheRightImageToAFractionOfAPixel) {
  // A blue quadrilateral with slanted edges, drawn to a sixteenth of a pixel and smoothed at its
  // edges; in the right image the same shape 37.3 px to the left.
  constexpr double kDisparityPx = 37.3;
  const auto draw = [](double shift_px) {
    cv::Mat image(240, 320, CV_8UC3, cv::Scalar(120, 122, 118));
    constexpr int kFraction = 16;
    std::vector<cv::Point> corners;
    for (const cv::Point2d& p :
         {cv::Point2d(150.2, 40.7), cv::Point2d(250.6, 95.1), cv::Point2d(205.3, 190.4), cv::Point2d(110.9, 150.8)})
      corners.emplace_back(cvRound((p.x - shift_px) * kFraction), cvRound(p.y * kFraction));
    cv::fillPoly(image, std::vector<std::vector<cv::Point>>{corners}, cv::Scalar(200, 60, 20), cv::LINE_AA, 4);
    return image;
  };
  const cv::Mat left = draw(0), right = draw(kDisparityPx);
  const auto blob = find_colour_blob(left, DetectorConfig{});
  ASSERT_TRUE(blob);
  const std::vector<OutlineMatch> matches = match_outline(*blob, left, right, 20, 60, DetectorConfig{});
  ASSERT_GT(matches.size(), 100u) << "both sides of most of its 150 rows";
  for (const OutlineMatch& m : matches) EXPECT_NEAR(m.disparity, kDisparityPx, 0.15) << "row " << m.v << ", u " << m.u;
  for (const OutlineMatch& m : match_outline(*blob, left, right, 40, 60, DetectorConfig{}))
    ADD_FAILURE() << "matched outside the band: row " << m.v << ", u " << m.u << ", disparity " << m.disparity;
}

TEST(ColourPart, TheTaskStatesTheWholeFootprintOrNone) {
  const DetectorConfig c =
      parse_detector_config("perception:\n  fixture_length_m: 0.07\n  fixture_width_m: 0.04\n", "t.yaml");
  EXPECT_EQ(c.fixture_length_m.value_or(0), 0.07);
  EXPECT_FALSE(c.fixture_height_m) << "the height is then measured";
  EXPECT_FALSE(DetectorConfig{}.fixture_length_m) << "no fixture size built in";
  for (const char* bad : {"perception:\n  fixture_length_m: 0.07\n", "perception:\n  fixture_height_m: -0.01\n",
                          "perception:\n  fixture_length_m: 0.04\n  fixture_width_m: 0.07\n"}) {
    try {
      parse_detector_config(bad, "t.yaml");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind("t.yaml: perception: ", 0), 0u) << what;
      EXPECT_NE(what.find("fixture_"), std::string::npos) << what;
    }
  }
}

TEST(ColourPart, AFixtureCutByTheImagesEdgeIsNotGuessedWithoutItsSize) {
  const Frame f = first_frame("table_a");
  const cv::Point2d centre = pixel_of(f, f.fixture_base);
  EXPECT_TRUE(fixtures_in(f, {static_cast<int>(centre.x), f.left.rows}, DetectorConfig{}).empty())
      << "half of it out of view and no size to complete it from";
}

TEST(ColourPart, ASliverAtTheEdgeIsNotGuessed) {
  const Frame f = first_frame("table_a");
  const cv::Point2d centre = pixel_of(f, f.fixture_base);
  const double half_px =
      0.5 * f.dataset.calibration.focal_px() * 0.045 / (f.T_base_camera.inverse() * f.fixture_base).z();
  // Only the corner region of the fixture in view, cut at both the right and the bottom edges.
  const cv::Size size(static_cast<int>(centre.x - 0.6 * half_px), static_cast<int>(centre.y - 0.6 * half_px));
  const std::vector<Detection> found = fixtures_in(f, size);
  EXPECT_TRUE(found.empty()) << found.size() << " fixture(s) guessed from a corner, the first "
                             << (found.empty() ? 0.0 : (found[0].p_base - f.fixture_base).norm())
                             << " m from the truth";
}

}  // namespace
}  // namespace vfix::perception
