#pragma once
// The signed distance to a closed mesh as the 1 kHz loop reads it.

#include "vfix/constraints/distance_grid.hpp"

namespace vfix::constraints {

/// Two grids: a fine one around the mesh, where the tool touches it and thin features (a bolt's
/// shank) must be resolved, inside a coarse one that reaches as far as the fixture can be felt.
/// Across the fine grid's outer shell the two are blended, so the field stays continuous.
class MeshDistanceField {
 public:
  struct Options {
    double fine_cell_m = 0.002;
    std::size_t fine_max_nodes = 24000;    ///< The fine cell grows for large meshes.
    std::size_t coarse_max_nodes = 48000;  ///< Sets the coarse cell.
  };

  MeshDistanceField() = default;
  /// reach_m: how far from the mesh the field is needed (tool radius + fixture range);
  /// contact_m: how far from the mesh the fine grid must reach (at least the tool radius).
  /// Throws std::invalid_argument when the mesh is not closed or the distances are not positive.
  MeshDistanceField(const TriangleMesh& mesh, double reach_m, double contact_m, const Options& options);
  MeshDistanceField(const TriangleMesh& mesh, double reach_m, double contact_m)
      : MeshDistanceField(mesh, reach_m, contact_m, Options{}) {}

  /// Signed distance and direction at p (mesh frame) [m]; false beyond reach. Constant time.
  bool sample(const Eigen::Vector3d& p_master_handle_m, GridSample* out) const noexcept;

  const DistanceGrid& fine() const noexcept { return fine_; }
  const DistanceGrid& coarse() const noexcept { return coarse_; }

 private:
  DistanceGrid fine_, coarse_;
  double blend_width_m_ = 0.0;
};

}  // namespace vfix::constraints
