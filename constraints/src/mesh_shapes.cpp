#include "vfix/constraints/mesh_shapes.hpp"

#include <assimp/scene.h>
#include <assimp/Exporter.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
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
  BoltShape b;
  b.shank_radius_m = shank_radius;
  b.shank_length_m = shank_length;
  b.head_width_m = head_across_flats;
  b.head_height_m = head_height;
  return make_bolt(b, segments, rings);
}

namespace {

// The annulus between two rings at one height, facing up or down.
void annulus(TriangleMesh* m, int inner, int outer, int segments, bool up) {
  for (int s = 0; s < segments; ++s) {
    const int s1 = (s + 1) % segments;
    if (up) {
      m->triangles.emplace_back(inner + s, outer + s1, inner + s1);
      m->triangles.emplace_back(inner + s, outer + s, outer + s1);
    } else {
      m->triangles.emplace_back(inner + s, inner + s1, outer + s1);
      m->triangles.emplace_back(inner + s, outer + s1, outer + s);
    }
  }
}

// The boundary of a hexagon (flats facing +-x) of the given width across flats along the ray at theta.
double hexagon_radius(double across_flats, double theta) {
  const double sector = std::fmod(theta + M_PI / 6.0, M_PI / 3.0) - M_PI / 6.0;
  return 0.5 * across_flats / std::cos(sector);
}

}  // namespace

TriangleMesh make_bolt(const BoltShape& b, int segments, int rings) {
  using Head = BoltShape::Head;
  const auto fail = [](const std::string& why) { throw std::invalid_argument("make_bolt: " + why); };
  if (segments % 6 != 0 || segments < 6 || rings < 1) fail("bad resolution");
  if (!(b.shank_radius_m > 0 && b.shank_length_m > 0 && b.head_height_m > 0)) fail("sizes must be positive");
  if (b.head_width_m <= 2.0 * b.shank_radius_m) fail("head narrower than shank");
  if (b.thread_pitch_m < 0 || (b.thread_pitch_m > 0 && !(b.thread_depth_m > 0 && b.thread_depth_m < b.shank_radius_m)))
    fail("a thread needs a depth between 0 and the shank's radius");
  if (b.head == Head::kFlange && !(b.flange_radius_m >= b.head_width_m / std::sqrt(3.0) && b.flange_thickness_m > 0 &&
                                   b.flange_thickness_m < b.head_height_m))
    fail("a flange must reach the hexagon's corners and be thinner than the head");
  if (b.head == Head::kSocketCap &&
      !(b.socket_across_flats_m > 0 && b.socket_across_flats_m * 2.0 / std::sqrt(3.0) < b.head_width_m &&
        b.socket_depth_m > 0 && b.socket_depth_m < b.head_height_m))
    fail("a socket must fit inside the head (narrower and shallower)");
  TriangleMesh m;
  const double L = b.shank_length_m, H = b.head_height_m;
  // The shank, from its end at z = 0 up to the head. Threaded: a helix cut into it, the crest at
  // shank_radius, a V profile down to the root, advancing one pitch per turn.
  int top;
  if (b.thread_pitch_m > 0) {
    const double pitch = b.thread_pitch_m;
    const auto helix = [&](double z) {
      return [&b, pitch, z](double th) {
        double u = z / pitch - th / (2.0 * M_PI);
        u -= std::floor(u);
        return b.shank_radius_m - b.thread_depth_m * (1.0 - std::abs(2.0 * u - 1.0));
      };
    };
    const int bands = std::max(1, static_cast<int>(std::ceil(8.0 * L / pitch)));
    top = add_ring(&m, segments, 0.0, helix(0.0));
    cap(&m, top, segments, 0.0, false);
    for (int k = 1; k <= bands; ++k) {
      const double z = L * k / bands;
      const int next = add_ring(&m, segments, z, helix(z));
      stitch(&m, top, next, segments);
      top = next;
    }
  } else {
    top = add_capped_tube(&m, b.shank_radius_m, L, segments, rings);
  }
  const auto hexagon = [&](double th) { return hexagon_radius(b.head_width_m, th); };
  const auto circle = [](double r) { return [r](double) { return r; }; };
  switch (b.head) {
    case Head::kHex: {
      const int low = add_ring(&m, segments, L, hexagon);
      annulus(&m, top, low, segments, false);
      const int high = add_ring(&m, segments, L + H, hexagon);
      stitch(&m, low, high, segments);
      cap(&m, high, segments, L + H, true);
      break;
    }
    case Head::kFlange: {
      const double t = b.flange_thickness_m;
      const int disc_low = add_ring(&m, segments, L, circle(b.flange_radius_m));
      annulus(&m, top, disc_low, segments, false);
      const int disc_high = add_ring(&m, segments, L + t, circle(b.flange_radius_m));
      stitch(&m, disc_low, disc_high, segments);
      const int hex_low = add_ring(&m, segments, L + t, hexagon);
      annulus(&m, hex_low, disc_high, segments, true);
      const int hex_high = add_ring(&m, segments, L + H, hexagon);
      stitch(&m, hex_low, hex_high, segments);
      cap(&m, hex_high, segments, L + H, true);
      break;
    }
    case Head::kSocketCap: {
      const double R = 0.5 * b.head_width_m;
      const int low = add_ring(&m, segments, L, circle(R));
      annulus(&m, top, low, segments, false);
      const int high = add_ring(&m, segments, L + H, circle(R));
      stitch(&m, low, high, segments);
      const auto socket = [&](double th) { return hexagon_radius(b.socket_across_flats_m, th + M_PI / 6.0); };
      const int rim = add_ring(&m, segments, L + H, socket);
      annulus(&m, rim, high, segments, true);
      const int floor = add_ring(&m, segments, L + H - b.socket_depth_m, socket);
      stitch(&m, rim, floor, segments);  // top above bottom: the walls face the axis, into the socket
      cap(&m, floor, segments, L + H - b.socket_depth_m, true);
      break;
    }
  }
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
