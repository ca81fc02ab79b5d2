#include "geometry.hpp"

#include <algorithm>
#include <cmath>

namespace vfix::perception {

using Eigen::Vector3d;

TablePlane::TablePlane(const Eigen::Vector4d& plane) : n(plane.head<3>().normalized()), d(plane[3] / plane.head<3>().norm()) {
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
  const int needed = std::max(4, static_cast<int>(0.05 * static_cast<double>(heights.size())));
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
  for (std::size_t k = 0; k < points.size(); ++k) {
    if (std::abs(heights[k] - f.height) > cfg.bolt_top_slab_m) continue;
    sum += points[k];
    ++f.support;
  }
  if (f.support < 4) return std::nullopt;
  const Vector3d centroid = sum / f.support;
  f.centre = centroid + (f.height - table.height(centroid)) * table.n;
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
  return f;
}

bool looks_like_bolt(const TopFace& t, const DetectorConfig& c, double slack) {
  return t.height >= c.bolt_min_height_m && t.height <= c.bolt_max_height_m && t.extent >= c.bolt_min_head_m / slack &&
         t.extent <= c.bolt_max_head_m * slack && t.shoulder <= c.bolt_max_head_m * slack;
}

}  // namespace vfix::perception
