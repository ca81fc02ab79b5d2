#pragma once
// Parametric CAD models of the task's parts (closed, outward-oriented, metres), and mesh export.
// The simulated world renders them; tests and benchmarks use them as known geometry.

#include <string>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::constraints {

/// Axis-aligned box centred at the origin with the given full sizes [m] (12 triangles).
TriangleMesh make_box(double sx, double sy, double sz);

/// Vertical cylinder, base at z = 0, `segments` around and `rings` bands along its height.
TriangleMesh make_cylinder(double radius, double height, int segments, int rings);

/// A hex bolt standing on z = 0: a shank cylinder of shank_radius and shank_length topped by a
/// hexagonal head (across flats, height), flats facing +-x. segments must be a multiple of 6; the
/// triangle count is segments * (2 * rings + 6); 72 and 11 give 2016 triangles, a CAD M10's order.
TriangleMesh make_hex_bolt(double shank_radius, double shank_length, double head_across_flats, double head_height,
                           int segments = 72, int rings = 11);

/// A bolt of any of the heads the scenes draw, standing on z = 0 (the shank's end), its axis z.
struct BoltShape {
  enum class Head { kHex, kFlange, kSocketCap } head = Head::kHex;
  double shank_radius_m = 0.005, shank_length_m = 0.04;
  /// kHex, kFlange: the hexagon's width across flats (flats facing +-x); kSocketCap: the round
  /// head's diameter.
  double head_width_m = 0.016;
  double head_height_m = 0.0064;                         ///< kFlange: the flange included.
  double flange_radius_m = 0, flange_thickness_m = 0;    ///< kFlange: a disc under the hexagon.
  double socket_across_flats_m = 0, socket_depth_m = 0;  ///< kSocketCap: the hexagon socket in its top.
  /// A modelled ISO metric thread along the whole shank (a helix of this pitch, its root this deep
  /// below shank_radius, which is the crest); 0: a smooth shank.
  double thread_pitch_m = 0, thread_depth_m = 0;
};

/// The bolt as a closed, outward-oriented mesh: `segments` around (a multiple of 6); the smooth
/// shank in `rings` bands, a threaded one in 8 bands per pitch. Throws std::invalid_argument naming
/// what does not fit (a head narrower than the shank, a socket wider than the head or deeper than
/// it, a flange narrower than the hexagon's corners or thicker than the head, a thread deeper
/// than the shank's radius).
TriangleMesh make_bolt(const BoltShape& shape, int segments = 72, int rings = 11);

/// A block (sx, sy, sz) standing on z = 0, centred on the z axis, with a blind vertical hole of
/// hole_radius and hole_depth from the centre of its top face. segments must be a multiple of 8.
TriangleMesh make_block_with_hole(double sx, double sy, double sz, double hole_radius, double hole_depth,
                                  int segments = 64);

/// Writes the mesh with assimp; the format follows the extension: .stl (binary), .ply (ASCII: assimp
/// 5.2 crashes reading back its own binary PLY), .obj.
/// Throws std::runtime_error naming the file.
void save_triangle_mesh(const TriangleMesh& mesh, const std::string& path);

}  // namespace vfix::constraints
