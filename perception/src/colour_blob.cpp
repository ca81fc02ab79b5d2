#include "colour_blob.hpp"

#include <opencv2/imgproc.hpp>

namespace vfix::perception {
namespace {

// The outer contour of the largest region of the task's colour in `bgr`, in the coordinates of
// the image `bgr` was cut from (offset); empty when there is none.
std::vector<cv::Point> largest_region(const cv::Mat& bgr, const DetectorConfig& c, const cv::Point& offset,
                                      cv::Mat* mask_out = nullptr) {
  cv::Mat hsv, mask, faint;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(c.hue_min, c.saturation_min, c.value_min), cv::Scalar(c.hue_max, 255, 255), mask);
  // A highlight on a shiny face washes its colour out: pixels of the hue that are only faintly
  // saturated join the region where they touch it (hysteresis), never on their own.
  cv::inRange(hsv, cv::Scalar(c.hue_min, c.saturation_min_touching, c.value_min), cv::Scalar(c.hue_max, 255, 255),
              faint);
  cv::Mat labels;
  const int n = cv::connectedComponents(faint, labels, 8, CV_32S);
  std::vector<uchar> touches(static_cast<std::size_t>(n), 0);
  for (int y = 0; y < mask.rows; ++y) {
    const uchar* m = mask.ptr<uchar>(y);
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < mask.cols; ++x)
      if (m[x]) touches[static_cast<std::size_t>(l[x])] = 1;
  }
  touches[0] = 0;  // the background of `faint`
  for (int y = 0; y < mask.rows; ++y) {
    uchar* m = mask.ptr<uchar>(y);
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < mask.cols; ++x) m[x] = touches[static_cast<std::size_t>(l[x])] ? 255 : 0;
  }
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, kernel);
  if (mask_out) *mask_out = mask.clone();
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE, offset);
  std::vector<cv::Point> best;
  double best_area = 0;
  for (auto& contour : contours) {
    const double a = cv::contourArea(contour);
    if (a > best_area) {
      best_area = a;
      best = std::move(contour);
    }
  }
  return best;
}

}  // namespace

std::optional<ColourBlob> find_colour_blob(const cv::Mat& full_bgr, const DetectorConfig& c, cv::Mat* colour_half) {
  if (colour_half) colour_half->release();
  if (full_bgr.channels() != 3) return std::nullopt;  // a grey camera sees no colour marks
  // The blob is found on a half-size image (a quarter of the work); its outline is then traced
  // again at full resolution inside its box, where the footprint's accuracy comes from.
  cv::Mat small;
  cv::resize(full_bgr, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  const std::vector<cv::Point> coarse = largest_region(small, c, cv::Point(0, 0), colour_half);
  if (colour_half && !colour_half->empty())  // a margin for the colour's soft edge
    cv::dilate(*colour_half, *colour_half, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  if (coarse.empty() || 4.0 * cv::contourArea(coarse) < c.fixture_min_area_px) return std::nullopt;
  const cv::Rect small_box = cv::boundingRect(coarse);
  const cv::Rect box =
      cv::Rect(2 * small_box.x - 4, 2 * small_box.y - 4, 2 * small_box.width + 8, 2 * small_box.height + 8) &
      cv::Rect(0, 0, full_bgr.cols, full_bgr.rows);
  std::vector<cv::Point> outline = largest_region(full_bgr(box), c, box.tl());
  if (outline.empty()) return std::nullopt;
  ColourBlob blob;
  blob.mask = cv::Mat::zeros(full_bgr.size(), CV_8U);
  cv::drawContours(blob.mask, std::vector<std::vector<cv::Point>>{outline}, 0, cv::Scalar(255),
                   cv::FILLED);  // fills the hole too
  cv::convexHull(outline, blob.hull);
  blob.box = cv::boundingRect(outline);
  blob.oriented_box = cv::minAreaRect(outline);
  blob.area_px = cv::countNonZero(blob.mask(blob.box));
  blob.touches_border = blob.box.x <= 2 || blob.box.y <= 2 || blob.box.br().x >= full_bgr.cols - 2 ||
                        blob.box.br().y >= full_bgr.rows - 2;
  return blob;
}

}  // namespace vfix::perception
