#include "synthetic_meshes.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace vfix::test {

using constraints::TriangleMesh;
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
    if (up) m->triangles.emplace_back(c, ring + s, ring + s1);
    else m->triangles.emplace_back(c, ring + s1, ring + s);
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

std::string write_temp_file(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "vfix_tests";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream out(path);
  out << text;
  if (!out) throw std::runtime_error("write_temp_file: cannot write " + path);
  return path;
}

void write_obj(const TriangleMesh& mesh, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error("write_obj: cannot write " + path);
  out.precision(9);
  for (const Vector3d& v : mesh.vertices_m) out << "v " << v.x() << ' ' << v.y() << ' ' << v.z() << '\n';
  for (const Vector3i& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

}  // namespace vfix::test
