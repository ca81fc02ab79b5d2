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

/// A block (sx, sy, sz) standing on z = 0, centred on the z axis, with a blind vertical hole of
/// hole_radius and hole_depth from the centre of its top face. segments must be a multiple of 8.
TriangleMesh make_block_with_hole(double sx, double sy, double sz, double hole_radius, double hole_depth,
                                  int segments = 64);

/// Writes the mesh with assimp; the format follows the extension: .stl (binary), .ply (ASCII: assimp
/// 5.2 crashes reading back its own binary PLY), .obj.
/// Throws std::runtime_error naming the file.
void save_triangle_mesh(const TriangleMesh& mesh, const std::string& path);

}  // namespace vfix::constraints
