#pragma once
// A triangle mesh in its own (part) frame, metres, and its loader.

#include <Eigen/Core>
#include <string>
#include <vector>

namespace vfix::constraints {

struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices_m;  ///< In the mesh (part) frame [m].
  std::vector<Eigen::Vector3i> triangles;   ///< Vertex indices, counter-clockwise seen from outside.

  /// Axis-aligned bounds of the vertices; precondition: at least one vertex.
  Eigen::Vector3d min_corner() const;
  Eigen::Vector3d max_corner() const;

  /// Number of undirected edges not shared by exactly two triangles (0 for a closed mesh).
  std::size_t open_edge_count() const;

  /// Throws std::invalid_argument naming `what` when the mesh is empty, has an out-of-range index,
  /// a non-finite vertex, a degenerate bound, or is not closed (a signed distance needs an inside).
  void validate_closed(const std::string& what) const;
};

/// Loads an STL, PLY or OBJ file (anything assimp reads), merges all its meshes into one,
/// welds identical vertices and multiplies coordinates by `scale` (e.g. 0.001 for a CAD file in
/// millimetres). Throws std::runtime_error naming the file when it is missing, unreadable or
/// holds no triangles.
TriangleMesh load_triangle_mesh(const std::string& path, double scale = 1.0);

/// vfix's checks of a mesh file before assimp reads it (load_triangle_mesh calls it): a size no CAD
/// model here has, a binary byte in a text format, a PLY header without an end_header line or with
/// more elements than bytes, a binary STL whose triangle count disagrees with its size. Throws
/// std::runtime_error naming the file.
void check_mesh_file(const std::string& path);

}  // namespace vfix::constraints
