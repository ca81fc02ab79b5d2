#include "geometry.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace vfix::perception {

using Eigen::Vector3d;

TablePlane::TablePlane(const Eigen::Vector4d& plane)
    : n(plane.head<3>().normalized()), d(plane[3] / plane.head<3>().norm()) {
  const Vector3d a = std::abs(n.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  e1 = n.cross(a).normalized();
  e2 = n.cross(e1);
}

std::optional<Vector3d> TablePlane::intersect(const Vector3d& o, const Vector3d& dir, double h) const {
  const double denom = n.dot(dir);
  if (std::abs(denom) < 1e-9) return std::nullopt;
  const double t = (h - d - n.dot(o)) / denom;
  if (t <= 0) return std::nullopt;
  return o + t * dir;
}

namespace {

constexpr double kUpperLayer = 0.3;   // of the top slab, below the top height
constexpr double kMostPull = 0.0008;  // [m]: more than the near half's pull on the centre

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

std::optional<TopFace> measure_top_face(const std::vector<Vector3d>& points, const TablePlane& table,
                                        const DetectorConfig& cfg) {
  std::vector<double> heights;
  heights.reserve(points.size());
  for (const Vector3d& p : points) heights.push_back(table.height(p));
  TopFace f;
  if (heights.empty()) return std::nullopt;
  // Start at the highest slab-thick layer that holds a real share of the points: a few stray
  // matches above the head (a blob of fattened disparity) do not make a top.
  const double lo = *std::min_element(heights.begin(), heights.end());
  const double bin = cfg.bolt_top_slab_m;
  std::vector<int> counts(static_cast<std::size_t>((percentile(heights, 1.0) - lo) / bin) + 1, 0);
  for (double h : heights) ++counts[std::min(counts.size() - 1, static_cast<std::size_t>((h - lo) / bin))];
  const int needed = std::max(6, static_cast<int>(0.05 * static_cast<double>(heights.size())));
  std::size_t top_bin = counts.size() - 1;
  while (top_bin > 0 && counts[top_bin] < needed) --top_bin;
  f.height = lo + (top_bin + 0.5) * bin;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<double> near_top;
    for (double h : heights)
      if (std::abs(h - f.height) <= 2.0 * cfg.bolt_top_slab_m) near_top.push_back(h);
    f.height = percentile(near_top, 0.5);
  }
  Vector3d sum = Vector3d::Zero();
  std::vector<double> slab_e1, slab_e2, upper_e1, upper_e2;
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (std::abs(heights[k] - f.height) > cfg.bolt_top_slab_m) continue;
    sum += points[k];
    slab_e1.push_back(points[k].dot(table.e1));
    slab_e2.push_back(points[k].dot(table.e2));
    if (heights[k] >= f.height - kUpperLayer * cfg.bolt_top_slab_m) {
      upper_e1.push_back(slab_e1.back());
      upper_e2.push_back(slab_e2.back());
    }
    ++f.support;
  }
  if (f.support < 4) return std::nullopt;
  const Vector3d centroid = sum / f.support;
  // The centre is midway between the face's edges (a head is centrally symmetric), not its
  // centroid, which the near side's extra points pull towards the camera. The edges are taken
  // from the face's upper layer: in a tilted view the chamfer and the top of the side of the
  // head's near half fall in the slab's lower part, and not those of its far half. Fewer points
  // make that estimate noisier, so where it strays from the whole slab's by more than any such
  // pull, the whole slab's is kept.
  auto midway = [](const std::vector<double>& a, const std::vector<double>& b) {
    constexpr double kEdge = 0.03;
    return Eigen::Vector2d(0.5 * (percentile(a, kEdge) + percentile(a, 1 - kEdge)),
                           0.5 * (percentile(b, kEdge) + percentile(b, 1 - kEdge)));
  };
  const Eigen::Vector2d slab_mid = midway(slab_e1, slab_e2);
  const Eigen::Vector2d upper_mid = upper_e1.size() >= 4 ? midway(upper_e1, upper_e2) : slab_mid;
  f.centre = table.point((upper_mid - slab_mid).norm() <= kMostPull ? upper_mid : slab_mid, f.height);
  // Sizes as twice the 95th percentile of the distance from the centre: a few stray matches at a
  // silhouette do not make a head look wider.
  const Eigen::Vector2d c2 = table.coords(centroid);
  std::vector<double> top_r, shoulder_r;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const double r = (table.coords(points[k]) - c2).norm();
    if (std::abs(heights[k] - f.height) <= cfg.bolt_top_slab_m) top_r.push_back(r);
    if (heights[k] >= f.height - cfg.bolt_shoulder_depth_m) shoulder_r.push_back(r);
  }
  f.extent = 2.0 * percentile(top_r, 0.95);
  f.shoulder = 2.0 * percentile(shoulder_r, 0.95);
  if (slab_e1.size() >= 12) {
    std::vector<cv::Point2f> face;
    face.reserve(slab_e1.size());
    for (std::size_t k = 0; k < slab_e1.size(); ++k)
      face.emplace_back(static_cast<float>(1000 * slab_e1[k]), static_cast<float>(1000 * slab_e2[k]));  // mm
    std::vector<cv::Point2f> hull;
    cv::convexHull(face, hull);
    const cv::RotatedRect box = cv::minAreaRect(hull);
    const double box_area = static_cast<double>(box.size.width) * box.size.height;
    if (box_area > 0) f.rectangularity = cv::contourArea(hull) / box_area;
  }
  return f;
}

namespace {

// The window [start, start + window_m] of the sorted heights moved onto its own mean, if it then
// holds enough of them.
std::optional<Slab> settled_slab(const std::vector<double>& heights_m, double start, double window_m, int min_points,
                                 double min_share) {
  const std::size_t n = heights_m.size();
  // The window's mean is pulled towards whichever of its ends holds more of the noise's tail:
  // move the window onto its own mean until it stays (a mean shift with a flat kernel).
  double centre = start + 0.5 * window_m;
  Slab s;
  for (int iteration = 0; iteration < 10; ++iteration) {
    const auto first = std::lower_bound(heights_m.begin(), heights_m.end(), centre - 0.5 * window_m);
    const auto last = std::upper_bound(first, heights_m.end(), centre + 0.5 * window_m);
    if (first == last) break;
    double sum = 0;
    for (auto it = first; it != last; ++it) sum += *it;
    s.points = static_cast<int>(last - first);
    const double mean = sum / s.points;
    const bool settled = std::abs(mean - centre) < 1e-5;
    centre = mean;
    if (settled) break;
  }
  s.height_m = centre;
  s.share = static_cast<double>(s.points) / static_cast<double>(n);
  if (s.points < min_points || s.share < min_share) return std::nullopt;
  return s;
}

}  // namespace

std::optional<Slab> top_slab(std::vector<double> heights_m, double window_m, int min_points, double min_share) {
  if (heights_m.empty()) return std::nullopt;
  std::sort(heights_m.begin(), heights_m.end());
  const std::size_t n = heights_m.size();
  const std::size_t needed =
      std::max<std::size_t>(std::max(1, min_points), static_cast<std::size_t>(std::ceil(min_share * n)));
  // The highest window [h_lo, h_lo + window] holding enough heights, scanning down from the top.
  std::optional<double> start;
  std::size_t hi = n;
  for (std::size_t lo = n; lo-- > 0;) {
    while (heights_m[hi - 1] - heights_m[lo] > window_m) --hi;
    if (hi - lo >= needed) {
      start = heights_m[lo];
      break;
    }
  }
  if (!start) return std::nullopt;
  return settled_slab(heights_m, *start, window_m, min_points, min_share);
}

std::optional<Slab> densest_slab(std::vector<double> heights_m, double window_m, int min_points, double min_share) {
  if (heights_m.empty()) return std::nullopt;
  std::sort(heights_m.begin(), heights_m.end());
  std::size_t best_lo = 0, best_count = 0, hi = 0;
  for (std::size_t lo = 0; lo < heights_m.size(); ++lo) {
    while (hi < heights_m.size() && heights_m[hi] - heights_m[lo] <= window_m) ++hi;
    if (hi - lo >= best_count) {  // ties: the higher
      best_count = hi - lo;
      best_lo = lo;
    }
  }
  return settled_slab(heights_m, heights_m[best_lo], window_m, min_points, min_share);
}

std::optional<Rectangle2d> fit_known_rectangle(const std::vector<FootprintEdge>& polygon, double length_m,
                                               double width_m, double tolerance_m) {
  // The orientation: the silhouette edges' directions averaged modulo a quarter turn (angles
  // times four), weighted by length.
  double s4 = 0, c4 = 0;
  for (const FootprintEdge& e : polygon) {
    if (!e.silhouette) continue;
    const Eigen::Vector2d d = e.b - e.a;
    const double a = 4.0 * std::atan2(d.y(), d.x());
    s4 += d.norm() * std::sin(a);
    c4 += d.norm() * std::cos(a);
  }
  if (std::hypot(s4, c4) < 2.0 * tolerance_m) return std::nullopt;  // too little outline to orient
  const double theta = 0.25 * std::atan2(s4, c4);
  const Eigen::Vector2d axis[2] = {{std::cos(theta), std::sin(theta)}, {-std::sin(theta), std::cos(theta)}};

  // Per axis: the polygon's extent, and whether a silhouette edge across the axis bounds each end.
  struct Span {
    double lo = 1e9, hi = -1e9;
    bool lo_seen = false, hi_seen = false;
  } span[2];
  for (const FootprintEdge& e : polygon)
    for (int i = 0; i < 2; ++i) {
      span[i].lo = std::min({span[i].lo, e.a.dot(axis[i]), e.b.dot(axis[i])});
      span[i].hi = std::max({span[i].hi, e.a.dot(axis[i]), e.b.dot(axis[i])});
    }
  const double across = std::sin(15.0 * M_PI / 180.0);
  for (const FootprintEdge& e : polygon) {
    const Eigen::Vector2d d = e.b - e.a;
    if (!e.silhouette || d.norm() < tolerance_m) continue;
    for (int i = 0; i < 2; ++i) {
      if (std::abs(d.normalized().dot(axis[i])) > across) continue;  // not across axis i
      const double at = 0.5 * (e.a + e.b).dot(axis[i]);
      span[i].lo_seen |= std::abs(at - span[i].lo) <= tolerance_m;
      span[i].hi_seen |= std::abs(at - span[i].hi) <= tolerance_m;
    }
  }
  // Try the long side along either axis; keep the fits the polygon agrees with.
  std::vector<Rectangle2d> fits;
  for (int long_axis = 0; long_axis < 2; ++long_axis) {
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    bool fits_here = true;
    for (int i = 0; i < 2; ++i) {
      const double size = i == long_axis ? length_m : width_m, extent = span[i].hi - span[i].lo;
      double c = 0;
      if (extent > size + tolerance_m) {
        fits_here = false;
      } else if (span[i].lo_seen && span[i].hi_seen) {
        fits_here &= std::abs(extent - size) <= tolerance_m;
        c = 0.5 * (span[i].lo + span[i].hi);
      } else if (span[i].lo_seen) {
        c = span[i].lo + 0.5 * size;
      } else if (span[i].hi_seen) {
        c = span[i].hi - 0.5 * size;
      } else {
        fits_here = false;  // both ends cut off: nowhere to anchor the size
      }
      centre += c * axis[i];
    }
    if (!fits_here) continue;
    double yaw = theta + (long_axis == 1 ? 0.5 * M_PI : 0.0);
    while (yaw > 0.5 * M_PI) yaw -= M_PI;
    while (yaw <= -0.5 * M_PI) yaw += M_PI;
    fits.push_back({centre, yaw});
  }
  if (fits.empty()) return std::nullopt;
  if (fits.size() == 2 && (fits[0].centre - fits[1].centre).norm() > tolerance_m) return std::nullopt;
  return fits[0];
}

std::string bolt_size_failure(const TopFace& t, const DetectorConfig& c, double slack) {
  // Written as negations: a NaN measurement fails.
  char text[128];
  const auto out = [&](const char* what, double value, const char* op, const char* key, double limit) {
    std::snprintf(text, sizeof text, "%s %.4f m %s %s %.4f", what, value, op, key, limit);
    return std::string(text);
  };
  if (!(t.height >= c.bolt_min_height_m)) return out("height", t.height, "<", "bolt_min_height_m", c.bolt_min_height_m);
  if (!(t.height <= c.bolt_max_height_m)) return out("height", t.height, ">", "bolt_max_height_m", c.bolt_max_height_m);
  if (!(t.extent >= c.bolt_min_head_m / slack))
    return out("top width", t.extent, "<", "bolt_min_head_m", c.bolt_min_head_m / slack);
  if (!(t.extent <= c.bolt_max_head_m * slack))
    return out("top width", t.extent, ">", "bolt_max_head_m", c.bolt_max_head_m * slack);
  if (!(t.shoulder <= c.bolt_max_head_m * slack))
    return out("shoulder width", t.shoulder, ">", "bolt_max_head_m", c.bolt_max_head_m * slack);
  return {};
}

bool has_bolt_size(const TopFace& t, const DetectorConfig& c, double slack) {
  return bolt_size_failure(t, c, slack).empty();
}

bool widens_below_top(const TopFace& t, const DetectorConfig& c) {
  return t.shoulder > c.bolt_max_shoulder_ratio * t.extent;
}

bool looks_like_bolt(const TopFace& t, const DetectorConfig& c) {
  return has_bolt_size(t, c) && !widens_below_top(t, c);
}

}  // namespace vfix::perception
