#include "vfix/constraints/mesh_distance_field.hpp"

#include <algorithm>
#include <stdexcept>

namespace vfix::constraints {

MeshDistanceField::MeshDistanceField(const TriangleMesh& mesh, double reach_m, double contact_m,
                                     const Options& options) {
  if (!(reach_m > 0.0) || !(contact_m > 0.0) || !(options.fine_cell_m > 0.0)) {
    throw std::invalid_argument("MeshDistanceField: reach, contact distance and cell must be > 0");
  }
  fine_ = build_mesh_distance_grid(mesh, contact_m + 3.0 * options.fine_cell_m, options.fine_cell_m,
                                   options.fine_max_nodes);
  blend_width_m_ = 2.0 * fine_.cell_m();
  coarse_ =
      build_mesh_distance_grid(mesh, std::max(reach_m, contact_m) + blend_width_m_, 1e-4, options.coarse_max_nodes);
}

bool MeshDistanceField::sample(const Eigen::Vector3d& p, GridSample* out) const noexcept {
  GridSample fine_sample;
  if (!fine_.sample(p, &fine_sample)) return coarse_.sample(p, out);
  // Distance to the fine grid's boundary: 0 on it, blend_width inside the blend shell.
  const double depth = std::min((p - fine_.origin_m()).minCoeff(), (fine_.max_corner_m() - p).minCoeff());
  GridSample coarse_sample;
  if (depth >= blend_width_m_ || !coarse_.sample(p, &coarse_sample)) {
    *out = fine_sample;
    return true;
  }
  const double w = depth / blend_width_m_;
  out->distance_m = w * fine_sample.distance_m + (1.0 - w) * coarse_sample.distance_m;
  const Eigen::Vector3d dir = w * fine_sample.direction + (1.0 - w) * coarse_sample.direction;
  const double n = dir.norm();
  out->direction = n > 1e-6 ? Eigen::Vector3d(dir / n) : Eigen::Vector3d::Zero();
  return true;
}

}  // namespace vfix::constraints
