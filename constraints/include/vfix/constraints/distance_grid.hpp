#pragma once
// A regular grid of distances to a surface, answered in bounded time by trilinear interpolation.
//
// Why a grid: the 1 kHz loop cannot afford FCL's mesh distance (56 us median, 270 us p99 for a
// 2000-triangle mesh on this machine, and a junk value when penetrating). The grid is built once
// per mesh or occupancy map, off the real-time thread, and a query then costs a few tens of
// nanoseconds whatever the triangle count.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::constraints {

struct GridSample {
  double distance_m = 0.0;    ///< Interpolated (signed) distance [m].
  Eigen::Vector3d direction;  ///< Unit direction of increasing distance (away from the surface
                              ///< outside, towards it inside); zero where it is undefined, e.g.
                              ///< deep inside across a medial axis.
};

class DistanceGrid {
 public:
  DistanceGrid() = default;

  const Eigen::Vector3d& origin_m() const noexcept { return origin_m_; }
  double cell_m() const noexcept { return cell_m_; }
  const Eigen::Vector3i& dims() const noexcept { return dims_; }
  std::size_t node_count() const noexcept { return nodes_.size(); }
  bool empty() const noexcept { return nodes_.empty(); }
  /// The far corner of the grid [m].
  Eigen::Vector3d max_corner_m() const noexcept {
    return origin_m_ + cell_m_ * (dims_ - Eigen::Vector3i::Ones()).cast<double>();
  }

  /// Trilinear sample at p (grid frame) [m]. Returns false outside the grid (out untouched).
  /// The distance is interpolated; the direction points from the interpolated closest surface
  /// point to p, which stays accurate around convex edges where interpolated gradients turn.
  /// Allocation-free and constant-time.
  bool sample(const Eigen::Vector3d& p_master_handle_m, GridSample* out) const noexcept;

  /// The stored distance at node (i, j, k) [m]; precondition: indices inside dims().
  double node_distance_m(int i, int j, int k) const noexcept { return nodes_[index(i, j, k)].distance; }
  Eigen::Vector3d node_position_m(int i, int j, int k) const noexcept {
    return origin_m_ + cell_m_ * Eigen::Vector3d(i, j, k);
  }

 private:
  friend DistanceGrid build_mesh_distance_grid(const TriangleMesh&, double, double, std::size_t);
  friend DistanceGrid build_ball_distance_grid(const std::vector<Eigen::Vector3d>&, double, const Eigen::Vector3d&,
                                               const Eigen::Vector3d&, double);
  struct Node {
    float distance;    // signed [m]
    float cx, cy, cz;  // closest surface point [m]
  };
  std::size_t index(int i, int j, int k) const noexcept {
    return (static_cast<std::size_t>(k) * static_cast<std::size_t>(dims_.y()) + static_cast<std::size_t>(j)) *
               static_cast<std::size_t>(dims_.x()) +
           static_cast<std::size_t>(i);
  }

  Eigen::Vector3d origin_m_ = Eigen::Vector3d::Zero();
  double cell_m_ = 1.0;
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<Node> nodes_;
};

/// Signed distance to a closed mesh (negative inside) over the mesh's bounds grown by margin_m on
/// every side. The cell is min_cell_m, or coarser when that would exceed max_nodes.
/// Precondition: mesh.validate_closed() passes (throws std::invalid_argument otherwise).
DistanceGrid build_mesh_distance_grid(const TriangleMesh& mesh, double margin_m, double min_cell_m = 0.003,
                                      std::size_t max_nodes = 64000);

/// Unsigned distance to the union of balls of one radius (e.g. occupied voxels), negative inside a
/// ball, over the box [lo, hi] with cell cell_m.
DistanceGrid build_ball_distance_grid(const std::vector<Eigen::Vector3d>& centres_m, double radius_m,
                                      const Eigen::Vector3d& lo_m, const Eigen::Vector3d& hi_m, double cell_m);

/// Exact closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          const Eigen::Vector3d& c) noexcept;

}  // namespace vfix::constraints
