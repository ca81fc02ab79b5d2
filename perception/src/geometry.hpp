#pragma once
// Small geometry shared by the detector's stages (internal to perception; Eigen only).

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "vfix/perception/detector_config.hpp"

namespace vfix::perception {

/// The table: n.x + d = 0 in the base frame, n pointing up (towards the camera), with an
/// orthonormal basis (e1, e2) of the plane for 2-D work on it.
struct TablePlane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double d = 0;
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX(), e2 = Eigen::Vector3d::UnitY();

  explicit TablePlane(const Eigen::Vector4d& plane);
  double height(const Eigen::Vector3d& p) const { return n.dot(p) + d; }
  Eigen::Vector2d coords(const Eigen::Vector3d& p) const { return {p.dot(e1), p.dot(e2)}; }
  /// The point at plane coordinates xy and height h.
  Eigen::Vector3d point(const Eigen::Vector2d& xy, double h) const { return (h - d) * n + xy.x() * e1 + xy.y() * e2; }
  /// Where the ray o + t dir meets the plane lifted by h; none when parallel or behind.
  std::optional<Eigen::Vector3d> intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& dir, double h) const;
};

/// One edge of a part's footprint polygon on the table (plane coordinates [m]); `silhouette`
/// when it comes from the part's outline in the image, not from the edge of the view.
struct FootprintEdge {
  Eigen::Vector2d a, b;
  bool silhouette = true;
};

/// A rectangle of known size on the table: centre (plane coordinates [m]) and the direction of
/// its long side (radians, in (-pi/2, pi/2]: a rectangle is the same turned by half a turn).
struct Rectangle2d {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double yaw = 0;
};

/// The length x width rectangle that a convex footprint polygon is the visible part of: its
/// silhouette edges give the orientation and, side by side, where the rectangle ends; sides the
/// view cut off are completed from the known size. None when the silhouette edges do not fix it
/// (no edge across an axis, or the long and short sides could be swapped and would move the
/// centre by more than `tolerance_m`) or when the polygon does not fit the size within it.
std::optional<Rectangle2d> fit_known_rectangle(const std::vector<FootprintEdge>& polygon, double length_m,
                                               double width_m, double tolerance_m);

/// The flat top among the heights of a part's points [m]: the highest `window_m` thick slab that
/// holds at least `min_points` of them and `min_share` of them all, moved onto its own mean. Its
/// sides, a hole, and what a shiny top mirrors (seen behind the mirror) all lie below the top.
/// None when no slab holds that many.
struct Slab {
  double height_m = 0;
  int points = 0;
  double share = 0;
};
std::optional<Slab> top_slab(std::vector<double> heights_m, double window_m, int min_points, double min_share);
/// The same for the `window_m` thick slab that holds the most heights (of two as full, the
/// higher): for heights whose errors go both ways.
std::optional<Slab> densest_slab(std::vector<double> heights_m, double window_m, int min_points, double min_share);

/// What the points of one standing part say about its top (heights along the table normal).
struct TopFace {
  double height = 0;       ///< Robust height of the top face [m].
  Eigen::Vector3d centre;  ///< Centroid of the top face's points, moved onto that height.
  double extent = 0;       ///< Horizontal size of the top face [m] (twice the 95th percentile radius).
  double shoulder = 0;     ///< The same for the points down to shoulder depth below the top [m].
  int support = 0;         ///< Points on the top face.
  /// How much of the smallest rectangle around the top face's points their convex hull fills: a
  /// box's top fills it (near 1), a hexagon 0.75, a circle 0.79. 0 with too few points to tell.
  double rectangularity = 0;
};

/// The top face of a cluster: from the highest slab-thick layer of heights that holds at least 5 %
/// of the points and at least 6 (robust to a few stray matches above the head), twice the median
/// of the points near it, so the estimate sits in the middle of the flat top's noise rather than
/// on its upper tail; the face is the points within the top slab, its centre midway between the
/// face's edges.
/// None with fewer than 4 points on it.
std::optional<TopFace> measure_top_face(const std::vector<Eigen::Vector3d>& points, const TablePlane& table,
                                        const DetectorConfig& config);

/// The size test of a bolt: top height, head size, and no wider than a head just below it.
/// `slack` widens the size limits, for the coarse grid whose edges are blurred by matching at
/// reduced resolution.
bool has_bolt_size(const TopFace& top, const DetectorConfig& config, double slack = 1.0);
/// Why has_bolt_size fails (e.g. "height 0.071 m > bolt_max_height_m 0.064"); empty when it passes.
std::string bolt_size_failure(const TopFace& top, const DetectorConfig& config, double slack = 1.0);

/// Whether the part is much wider just below its top than the top itself: a ball or a dome has a
/// small flat-looking cap but widens quickly below it; a head does not. Only meaningful when the
/// top face is measured sharp and whole (on the coarse grid, or with stereo holes in the top, a
/// head's top looks as narrow).
bool widens_below_top(const TopFace& top, const DetectorConfig& config);

/// The whole shape test of a bolt on a sharp measurement: its size, and not widening below its top.
bool looks_like_bolt(const TopFace& top, const DetectorConfig& config);

}  // namespace vfix::perception
