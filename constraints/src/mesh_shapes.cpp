#include "vfix/constraints/mesh_shapes.hpp"

#include <assimp/scene.h>
#include <assimp/Exporter.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace vfix::constraints {

using Eigen::Vector3d;
using Eigen::Vector3i;

TriangleMesh make_box(double sx, double sy, double sz) {
  TriangleMesh m;
  for (int i = 0; i < 8; ++i) {
    m.vertices_m.emplace_back((i & 1 ? 0.5 : -0.5) * sx, (i & 2 ? 0.5 : -0.5) * sy, (i & 4 ? 0.5 : -0.5) * sz);
  }
  // Faces as quads (outward, counter-clockwise), split into two triangles each.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.triangles.emplace_back(q[0], q[1], q[2]);
    m.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return m;
}

namespace {

// A ring of points at height z; `radius_at(theta)` gives the distance from the axis.
template <class Radius>
int add_ring(TriangleMesh* m, int segments, double z, Radius radius_at) {
  const int first = static_cast<int>(m->vertices_m.size());
  for (int s = 0; s < segments; ++s) {
    const double th = 2.0 * M_PI * s / segments;
    const double r = radius_at(th);
    m->vertices_m.emplace_back(r * std::cos(th), r * std::sin(th), z);
  }
  return first;
}

// Quads between ring a (below) and ring b (above), facing outwards.
void stitch(TriangleMesh* m, int a, int b, int segments) {
  for (int s = 0; s < segments; ++s) {
    const int s1 = (s + 1) % segments;
    m->triangles.emplace_back(a + s, a + s1, b + s1);
    m->triangles.emplace_back(a + s, b + s1, b + s);
  }
}

// A fan closing a ring with a centre vertex; `up` tells which way the cap faces.
void cap(TriangleMesh* m, int ring, int segments, double z, bool up) {
  const int c = static_cast<int>(m->vertices_m.size());
  m->vertices_m.emplace_back(0.0, 0.0, z);
  for (int s = 0; s < segments; ++s) {
    const int s1 = (s + 1) % segments;
    if (up)
      m->triangles.emplace_back(c, ring + s, ring + s1);
    else
      m->triangles.emplace_back(c, ring + s1, ring + s);
  }
}

// The open side of a vertical cylinder from z = 0 to height in `rings` bands; closed at the
// bottom. Returns the index of its top ring.
int add_capped_tube(TriangleMesh* m, double radius, double height, int segments, int rings) {
  auto r = [&](double) { return radius; };
  int prev = add_ring(m, segments, 0.0, r);
  cap(m, prev, segments, 0.0, false);
  for (int k = 1; k <= rings; ++k) {
    const int next = add_ring(m, segments, height * k / rings, r);
    stitch(m, prev, next, segments);
    prev = next;
  }
  return prev;
}

}  // namespace

TriangleMesh make_cylinder(double radius, double height, int segments, int rings) {
  TriangleMesh m;
  const int top = add_capped_tube(&m, radius, height, segments, rings);
  cap(&m, top, segments, height, true);
  return m;
}

TriangleMesh make_hex_bolt(double shank_radius, double shank_length, double head_across_flats, double head_height,
                           int segments, int rings) {
  if (segments % 6 != 0 || segments < 6 || rings < 1) throw std::invalid_argument("make_hex_bolt: bad resolution");
  if (head_across_flats <= 2.0 * shank_radius) throw std::invalid_argument("make_hex_bolt: head narrower than shank");
  TriangleMesh m;
  // The hexagon's boundary along the ray at theta (flats facing +-x at theta = 0 after rotation by 30 deg).
  const double apothem = 0.5 * head_across_flats;
  auto hex = [&](double th) {
    const double sector = std::fmod(th + M_PI / 6.0, M_PI / 3.0) - M_PI / 6.0;
    return apothem / std::cos(sector);
  };
  const int prev = add_capped_tube(&m, shank_radius, shank_length, segments, rings);
  // Underside of the head: an annulus facing down from the shank circle out to the hexagon.
  const int hex_low = add_ring(&m, segments, shank_length, hex);
  for (int s = 0; s < segments; ++s) {
    const int s1 = (s + 1) % segments;
    m.triangles.emplace_back(prev + s, prev + s1, hex_low + s1);
    m.triangles.emplace_back(prev + s, hex_low + s1, hex_low + s);
  }
  const int hex_high = add_ring(&m, segments, shank_length + head_height, hex);
  stitch(&m, hex_low, hex_high, segments);
  cap(&m, hex_high, segments, shank_length + head_height, true);
  return m;
}

// The boundary of a sx x sy rectangle along the ray at angle theta from its centre.
double rectangle_radius(double sx, double sy, double theta) {
  const double c = std::abs(std::cos(theta)), s = std::abs(std::sin(theta));
  return std::min(c > 1e-12 ? 0.5 * sx / c : 1e300, s > 1e-12 ? 0.5 * sy / s : 1e300);
}

TriangleMesh make_block_with_hole(double sx, double sy, double sz, double hole_radius, double hole_depth,
                                  int segments) {
  if (segments % 8 != 0 || segments < 8) throw std::invalid_argument("make_block_with_hole: segments % 8 != 0");
  if (!(hole_radius > 0 && 2 * hole_radius < std::min(sx, sy) && hole_depth > 0 && hole_depth < sz)) {
    throw std::invalid_argument("make_block_with_hole: the hole must fit inside the block");
  }
  TriangleMesh m;
  // Every ring uses the same angles, so each band is a quad strip without T-junctions; the angle
  // nearest each corner is moved onto it so the block keeps its corners.
  std::vector<double> angles(segments);
  for (int k = 0; k < segments; ++k) angles[k] = 2.0 * M_PI * k / segments;
  const double corner = std::atan2(sy, sx);
  for (double c : {corner, M_PI - corner, M_PI + corner, 2.0 * M_PI - corner}) {
    auto nearest = std::min_element(angles.begin(), angles.end(),
                                    [&](double a, double b) { return std::abs(a - c) < std::abs(b - c); });
    *nearest = c;
  }
  auto ring = [&](double z, double radius_or_negative_for_rectangle) {
    const int first = static_cast<int>(m.vertices_m.size());
    for (double th : angles) {
      const double r =
          radius_or_negative_for_rectangle < 0 ? rectangle_radius(sx, sy, th) : radius_or_negative_for_rectangle;
      m.vertices_m.emplace_back(r * std::cos(th), r * std::sin(th), z);
    }
    return first;
  };
  const int bottom = ring(0.0, -1);
  cap(&m, bottom, segments, 0.0, false);
  const int top = ring(sz, -1);
  stitch(&m, bottom, top, segments);
  const int hole_top = ring(sz, hole_radius);
  for (int s = 0; s < segments; ++s) {  // the top face: from the hole's rim out to the block's edge
    const int s1 = (s + 1) % segments;
    m.triangles.emplace_back(hole_top + s, top + s1, hole_top + s1);
    m.triangles.emplace_back(hole_top + s, top + s, top + s1);
  }
  const int hole_bottom = ring(sz - hole_depth, hole_radius);
  stitch(&m, hole_top, hole_bottom, segments);  // top above bottom: faces the axis, into the hole
  cap(&m, hole_bottom, segments, sz - hole_depth, true);
  return m;
}

void save_triangle_mesh(const TriangleMesh& mesh, const std::string& path) {
  const auto dot = path.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  const char* format = ext == "stl" ? "stlb" : ext == "ply" ? "ply" : ext == "obj" ? "obj" : nullptr;
  if (format == nullptr)
    throw std::runtime_error("mesh file " + path + ": unknown extension (expected .stl, .ply or .obj)");
  aiScene scene;
  scene.mRootNode = new aiNode();
  scene.mNumMaterials = 1;
  scene.mMaterials = new aiMaterial* [1] { new aiMaterial() };
  scene.mNumMeshes = 1;
  scene.mMeshes = new aiMesh* [1] { new aiMesh() };
  scene.mRootNode->mNumMeshes = 1;
  scene.mRootNode->mMeshes = new unsigned[1]{0};
  aiMesh* out = scene.mMeshes[0];
  out->mMaterialIndex = 0;
  out->mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out->mNumVertices = static_cast<unsigned>(mesh.vertices_m.size());
  out->mVertices = new aiVector3D[out->mNumVertices];
  for (unsigned i = 0; i < out->mNumVertices; ++i) {
    const Vector3d& v = mesh.vertices_m[i];
    out->mVertices[i] = aiVector3D(static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z()));
  }
  out->mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  out->mFaces = new aiFace[out->mNumFaces];
  for (unsigned f = 0; f < out->mNumFaces; ++f) {
    out->mFaces[f].mNumIndices = 3;
    out->mFaces[f].mIndices =
        new unsigned[3]{static_cast<unsigned>(mesh.triangles[f][0]), static_cast<unsigned>(mesh.triangles[f][1]),
                        static_cast<unsigned>(mesh.triangles[f][2])};
  }
  Assimp::Exporter exporter;
  if (exporter.Export(&scene, format, path) != AI_SUCCESS) {
    throw std::runtime_error("mesh file " + path + ": cannot write it (" + exporter.GetErrorString() + ")");
  }
}

}  // namespace vfix::constraints
