#pragma once
// Closed, outward-oriented meshes of known shape for tests and benchmarks.

#include <string>

#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::test {

/// Axis-aligned box centred at the origin with the given full sizes [m] (12 triangles).
constraints::TriangleMesh make_box(double sx, double sy, double sz);

/// Vertical cylinder, base at z = 0, `segments` around and `rings` bands along its height.
constraints::TriangleMesh make_cylinder(double radius, double height, int segments, int rings);

/// A hex bolt standing on z = 0: a threaded-shank cylinder of shank_radius and shank_length topped
/// by a hexagonal head (across flats, height). segments must be a multiple of 6; the triangle count
/// is segments * (2 * rings + 6). segments 72, rings 11: 2016 triangles, about a CAD M10 bolt's.
constraints::TriangleMesh make_hex_bolt(double shank_radius, double shank_length, double head_across_flats,
                                        double head_height, int segments = 72, int rings = 11);

/// Writes `text` to a file of that name in a temporary folder of the tests; returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);

/// Writes a Wavefront OBJ file (for loader tests).
void write_obj(const constraints::TriangleMesh& mesh, const std::string& path);

}  // namespace vfix::test
