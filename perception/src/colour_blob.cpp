#include "colour_blob.hpp"

#include <opencv2/imgproc.hpp>

namespace vfix::perception {

std::optional<ColourBlob> find_colour_blob(const cv::Mat& bgr, const DetectorConfig& c) {
  if (bgr.channels() != 3) return std::nullopt;  // a grey camera sees no colour marks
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
  if (best < 0 || best_area < c.fixture_min_area_px) return std::nullopt;
  // A blob cut by the image border is not the whole silhouette: its footprint would be wrong.
  const cv::Rect box = cv::boundingRect(contours[best]);
  if (box.x <= 1 || box.y <= 1 || box.br().x >= bgr.cols - 1 || box.br().y >= bgr.rows - 1) return std::nullopt;
  ColourBlob blob;
  blob.mask = cv::Mat::zeros(bgr.size(), CV_8U);
  cv::drawContours(blob.mask, contours, best, cv::Scalar(255), cv::FILLED);  // fills the hole too
  cv::convexHull(contours[best], blob.hull);
  blob.box = box;
  blob.area_px = cv::countNonZero(blob.mask);
  return blob;
}

}  // namespace vfix::perception
