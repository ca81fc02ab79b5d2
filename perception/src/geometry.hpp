#pragma once
// Small geometry shared by the detector's stages (internal to perception; Eigen only).

#include <Eigen/Geometry>
#include <optional>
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

/// What the points of one standing part say about its top (heights along the table normal).
struct TopFace {
  double height = 0;           ///< Robust height of the top face [m].
  Eigen::Vector3d centre;      ///< Centroid of the top face's points, moved onto that height.
  double extent = 0;           ///< Horizontal size of the top face [m] (twice the 95th percentile radius).
  double shoulder = 0;         ///< The same for the points down to shoulder depth below the top [m].
  int support = 0;             ///< Points on the top face.
};

/// The top face of a cluster: from the highest slab-thick layer of heights that holds at least 5 %
/// of the points (robust to stray points above the head), twice the median of the points near
/// it, so the estimate sits in the middle of the flat top's noise rather than on its upper tail;
/// the face is the points within the top slab.
/// None with fewer than 4 points on it.
std::optional<TopFace> measure_top_face(const std::vector<Eigen::Vector3d>& points, const TablePlane& table,
                                        const DetectorConfig& config);

/// The shape test of a bolt: top height, head size, and no wider than a head just below it (a
/// ball or a dome has a small flat-looking cap but widens quickly below it). `slack` widens the
/// size limits, for the coarse grid whose edges are blurred by matching at reduced resolution.
bool looks_like_bolt(const TopFace& top, const DetectorConfig& config, double slack = 1.0);

}  // namespace vfix::perception
