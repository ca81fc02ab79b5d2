#include "colour_blob.hpp"

#include <opencv2/imgproc.hpp>

namespace vfix::perception {

std::optional<ColourBlob> find_colour_blob(const cv::Mat& full_bgr, const DetectorConfig& c) {
  if (full_bgr.channels() != 3) return std::nullopt;  // a grey camera sees no colour marks
  // The blob is found on a half-size image (a quarter of the work); its outline is then traced
  // again at full resolution inside its box, where the footprint's accuracy comes from.
  cv::Mat bgr;
  cv::resize(full_bgr, bgr, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(c.hue_min, c.saturation_min, c.value_min), cv::Scalar(c.hue_max, 255, 255), mask);
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, kernel);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  int best = -1;
  double best_area = 0;
  for (int i = 0; i < static_cast<int>(contours.size()); ++i) {
    const double a = cv::contourArea(contours[i]);
    if (a > best_area) {
      best_area = a;
      best = i;
    }
  }
  if (best < 0 || 4.0 * best_area < c.fixture_min_area_px) return std::nullopt;
  // A blob cut by the image border is not the whole silhouette: its footprint would be wrong.
  const cv::Rect small_box = cv::boundingRect(contours[best]);
  if (small_box.x <= 1 || small_box.y <= 1 || small_box.br().x >= bgr.cols - 1 || small_box.br().y >= bgr.rows - 1) {
    return std::nullopt;
  }
  const cv::Rect box = cv::Rect(2 * small_box.x - 4, 2 * small_box.y - 4, 2 * small_box.width + 8, 2 * small_box.height + 8) &
                       cv::Rect(0, 0, full_bgr.cols, full_bgr.rows);
  cv::Mat hsv_full, mask_full;
  cv::cvtColor(full_bgr(box), hsv_full, cv::COLOR_BGR2HSV);
  cv::inRange(hsv_full, cv::Scalar(c.hue_min, c.saturation_min, c.value_min), cv::Scalar(c.hue_max, 255, 255), mask_full);
  cv::morphologyEx(mask_full, mask_full, cv::MORPH_OPEN, kernel);
  cv::morphologyEx(mask_full, mask_full, cv::MORPH_CLOSE, kernel);
  std::vector<std::vector<cv::Point>> full_contours;
  cv::findContours(mask_full, full_contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE, box.tl());
  int biggest = -1;
  double biggest_area = 0;
  for (int i = 0; i < static_cast<int>(full_contours.size()); ++i) {
    const double a = cv::contourArea(full_contours[i]);
    if (a > biggest_area) {
      biggest_area = a;
      biggest = i;
    }
  }
  if (biggest < 0) return std::nullopt;
  ColourBlob blob;
  blob.mask = cv::Mat::zeros(full_bgr.size(), CV_8U);
  cv::drawContours(blob.mask, full_contours, biggest, cv::Scalar(255), cv::FILLED);  // fills the hole too
  cv::convexHull(full_contours[biggest], blob.hull);
  blob.box = cv::boundingRect(full_contours[biggest]);
  blob.oriented_box = cv::minAreaRect(full_contours[biggest]);
  const cv::Moments m = cv::moments(blob.mask(blob.box), true);
  if (m.m00 > 0) blob.centroid_px = cv::Point2d(blob.box.x + m.m10 / m.m00, blob.box.y + m.m01 / m.m00);
  blob.area_px = cv::countNonZero(blob.mask(blob.box));
  return blob;
}

}  // namespace vfix::perception
