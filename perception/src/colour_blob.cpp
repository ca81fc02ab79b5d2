#include "colour_blob.hpp"

#include <algorithm>
#include <array>
#include <opencv2/imgproc.hpp>

namespace vfix::perception {
namespace {

// Pixels whose hue lies in [hue_lo, hue_hi] (OpenCV's 0-180 circle: a band past either end wraps
// round) and whose saturation and value reach the given minima.
cv::Mat hue_band(const cv::Mat& hsv, int hue_lo, int hue_hi, int saturation_min, int value_min) {
  constexpr int kHueTurn = 180;
  cv::Mat band;
  const auto in_range = [&](int lo, int hi) {
    cv::Mat part;
    cv::inRange(hsv, cv::Scalar(lo, saturation_min, value_min), cv::Scalar(hi, 255, 255), part);
    band = band.empty() ? part : (band | part);
  };
  if (hue_hi - hue_lo >= kHueTurn - 1) {
    in_range(0, kHueTurn - 1);
    return band;
  }
  in_range(std::max(hue_lo, 0), std::min(hue_hi, kHueTurn - 1));
  if (hue_lo < 0) in_range(hue_lo + kHueTurn, kHueTurn - 1);
  if (hue_hi >= kHueTurn) in_range(0, hue_hi - kHueTurn);
  return band;
}

// The pixels of the task's colour, with what joins them by hysteresis, opened and closed.
cv::Mat colour_mask(const cv::Mat& bgr, const DetectorConfig& c) {
  cv::Mat hsv, mask;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::inRange(hsv, cv::Scalar(c.hue_min, c.saturation_min, c.value_min), cv::Scalar(c.hue_max, 255, 255), mask);
  // A highlight on a shiny face washes its colour out, and where a channel clips the hue slides:
  // faintly saturated pixels, and pixels of a nearby hue, join the region where they touch it
  // (hysteresis), never on their own.
  const cv::Mat faint = hue_band(hsv, c.hue_min - c.hue_margin_touching, c.hue_max + c.hue_margin_touching,
                                 c.saturation_min_touching, c.value_min);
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
  return mask;
}

// The outer contour of the largest region of the task's colour in `bgr`, in the coordinates of
// the image `bgr` was cut from (offset); empty when there is none.
std::vector<cv::Point> largest_region(const cv::Mat& bgr, const DetectorConfig& c, const cv::Point& offset,
                                      cv::Mat* mask_out = nullptr) {
  cv::Mat mask = colour_mask(bgr, c);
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

// Where on row v the colour changes most near the boundary between pixels x - 1 and x (the mask's
// edge), to a fraction of a pixel: the peak of the colour difference between neighbours,
// refined by a parabola. In pixel coordinates (a pixel's centre is its integer column).
double subpixel_edge(const cv::Mat& bgr, int v, int x) {
  constexpr int kReachPx = 2;
  const cv::Vec3b* row = bgr.ptr<cv::Vec3b>(v);
  const auto step = [&](int b) {  // between b - 1 and b
    if (b < 1 || b >= bgr.cols) return 0.0;
    const cv::Vec3b p = row[b - 1], q = row[b];
    return static_cast<double>(std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]));
  };
  int best = x;
  for (int b = x - kReachPx; b <= x + kReachPx; ++b)
    if (step(b) > step(best)) best = b;
  const double l = step(best - 1), c = step(best), r = step(best + 1), curvature = l - 2 * c + r;
  const double offset = curvature < 0 ? std::clamp(0.5 * (l - r) / curvature, -0.5, 0.5) : 0.0;
  return best - 0.5 + offset;
}

std::vector<OutlineMatch> match_outline(const ColourBlob& left_blob, const cv::Mat& left_bgr, const cv::Mat& right_bgr,
                                        int disparity_lo, int disparity_hi, const DetectorConfig& config) {
  std::vector<OutlineMatch> matches;
  if (right_bgr.channels() != 3 || left_bgr.type() != right_bgr.type() || left_blob.mask.size() != right_bgr.size() ||
      left_bgr.size() != right_bgr.size() || disparity_hi < disparity_lo)
    return matches;
  const cv::Rect box = left_blob.box;
  const int cols = right_bgr.cols;
  // The columns the disparities reach, and one more each side: an edge's outer neighbour.
  const cv::Rect crop =
      cv::Rect(box.x - disparity_hi - 1, box.y, box.width + disparity_hi - disparity_lo + 2, box.height) &
      cv::Rect(0, 0, cols, right_bgr.rows);
  if (crop.empty()) return matches;
  const cv::Mat right = colour_mask(right_bgr(crop), config);
  constexpr int kBorderPx = 2;  // an outline this close to the image's edge is the edge's
  // The blob's first and last column on each row of its box (first > last: an empty row).
  std::vector<int> first(static_cast<std::size_t>(box.height)), last(first.size());
  for (int y = 0; y < box.height; ++y) {
    const uchar* left_row = left_blob.mask.ptr<uchar>(box.y + y);
    int a = box.x, b = box.br().x - 1;
    while (a <= b && !left_row[a]) ++a;
    while (b >= a && !left_row[b]) --b;
    first[static_cast<std::size_t>(y)] = a;
    last[static_cast<std::size_t>(y)] = b;
  }
  // Where the outline runs along the row the edge's column is ill defined: only outline at least
  // 45 degrees steep is matched.
  const auto steep = [&](const std::vector<int>& edge, int y) {
    if (y < 1 || y + 1 >= box.height) return false;
    const auto i = static_cast<std::size_t>(y);
    return first[i - 1] <= last[i - 1] && first[i + 1] <= last[i + 1] && std::abs(edge[i + 1] - edge[i - 1]) <= 2;
  };
  // The matches of the blob's left and right edges, by row.
  std::array<std::vector<std::optional<OutlineMatch>>, 2> per_side;
  for (auto& side : per_side) side.resize(static_cast<std::size_t>(box.height));
  for (int y = 0; y < box.height; ++y) {
    const int v = box.y + y;
    const int a = first[static_cast<std::size_t>(y)], b = last[static_cast<std::size_t>(y)];
    if (a > b || a <= kBorderPx || b >= cols - 1 - kBorderPx) continue;
    const uchar* right_row = right.ptr<uchar>(v - crop.y);
    // The right image's edges of the colour within the disparities searched, in image columns.
    const auto set = [&](int x) { return x >= crop.x && x < crop.br().x && right_row[x - crop.x] != 0; };
    const int a_lo = a - disparity_hi, a_hi = a - disparity_lo;
    if (a_lo > kBorderPx && steep(first, y)) {
      int x = std::max(a_lo, crop.x);
      while (x <= a_hi && !set(x)) ++x;
      if (x <= a_hi && x - 1 >= crop.x && !set(x - 1)) {
        const double u = subpixel_edge(left_bgr, v, a);
        per_side[0][static_cast<std::size_t>(y)] = {u, v, u - subpixel_edge(right_bgr, v, x)};
      }
    }
    const int b_lo = b - disparity_hi, b_hi = b - disparity_lo;
    if (steep(last, y)) {
      int x = std::min(b_hi, crop.br().x - 1);
      while (x >= b_lo && !set(x)) --x;
      if (x >= b_lo && x + 1 < crop.br().x && !set(x + 1)) {
        const double u = subpixel_edge(left_bgr, v, b + 1);
        per_side[1][static_cast<std::size_t>(y)] = {u, v, u - subpixel_edge(right_bgr, v, x + 1)};
      }
    }
  }
  // A slanted edge is a staircase of pixels whose steps fall on other rows in the two images, so
  // a row's disparity is off by up to a pixel in a pattern that repeats every few rows: each
  // match gets the mean disparity of its side's matches within kSmoothRows rows.
  constexpr int kSmoothRows = 3, kMinRows = 5;
  for (const auto& side : per_side)
    for (int y = 0; y < box.height; ++y) {
      if (!side[static_cast<std::size_t>(y)]) continue;
      double sum = 0;
      int n = 0;
      for (int j = std::max(0, y - kSmoothRows); j <= std::min(box.height - 1, y + kSmoothRows); ++j)
        if (const auto& m = side[static_cast<std::size_t>(j)]) {
          sum += m->disparity;
          ++n;
        }
      if (n < kMinRows) continue;
      OutlineMatch m = *side[static_cast<std::size_t>(y)];
      m.disparity = sum / n;
      matches.push_back(m);
    }
  return matches;
}

}  // namespace vfix::perception
