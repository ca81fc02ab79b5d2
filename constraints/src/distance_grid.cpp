#include "vfix/constraints/distance_grid.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace vfix::constraints {

using Eigen::Vector3d;
using Eigen::Vector3i;

Vector3d closest_point_on_triangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                   const Vector3d& c) noexcept {
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

bool DistanceGrid::sample(const Vector3d& p, GridSample* out) const noexcept {
  if (nodes_.empty()) return false;
  const Vector3d u = (p - origin_m_) / cell_m_;
  // The negated comparison also rejects NaN.
  if (!(u.x() >= 0.0 && u.y() >= 0.0 && u.z() >= 0.0)) return false;
  if (!(u.x() < dims_.x() - 1 && u.y() < dims_.y() - 1 && u.z() < dims_.z() - 1)) return false;
  const int i = static_cast<int>(u.x()), j = static_cast<int>(u.y()), k = static_cast<int>(u.z());
  const double fx = u.x() - i, fy = u.y() - j, fz = u.z() - k;
  const std::size_t sx = 1, sy = static_cast<std::size_t>(dims_.x()), sz = sy * static_cast<std::size_t>(dims_.y());
  const std::size_t base = index(i, j, k);
  const std::array<std::size_t, 8> idx{base,      base + sx,      base + sy,      base + sx + sy,
                                       base + sz, base + sx + sz, base + sy + sz, base + sx + sy + sz};
  const std::array<double, 8> w{
      (1 - fx) * (1 - fy) * (1 - fz), fx * (1 - fy) * (1 - fz), (1 - fx) * fy * (1 - fz), fx * fy * (1 - fz),
      (1 - fx) * (1 - fy) * fz,       fx * (1 - fy) * fz,       (1 - fx) * fy * fz,       fx * fy * fz};
  double d = 0.0;
  Vector3d c = Vector3d::Zero();
  std::array<double, 8> nd;
  for (int n = 0; n < 8; ++n) {
    const Node& node = nodes_[idx[n]];
    nd[n] = node.distance;
    d += w[n] * node.distance;
    c += w[n] * Vector3d(node.cx, node.cy, node.cz);
  }
  out->distance_m = d;
  const Vector3d g((1 - fy) * (1 - fz) * (nd[1] - nd[0]) + fy * (1 - fz) * (nd[3] - nd[2]) +
                       (1 - fy) * fz * (nd[5] - nd[4]) + fy * fz * (nd[7] - nd[6]),
                   (1 - fx) * (1 - fz) * (nd[2] - nd[0]) + fx * (1 - fz) * (nd[3] - nd[1]) +
                       (1 - fx) * fz * (nd[6] - nd[4]) + fx * fz * (nd[7] - nd[5]),
                   (1 - fx) * (1 - fy) * (nd[4] - nd[0]) + fx * (1 - fy) * (nd[5] - nd[1]) +
                       (1 - fx) * fy * (nd[6] - nd[2]) + fx * fy * (nd[7] - nd[3]));
  const double gn = g.norm();  // |grad d| * cell: about one cell where the field is a distance
  // From the interpolated closest point to p (towards it inside): smooth around convex edges,
  // where interpolated gradients turn cell by cell. Where it disagrees with the gradient of the
  // interpolated distance (concave corners, medial axes, the surface itself) the gradient decides.
  const Vector3d away = (d < 0.0 ? -1.0 : 1.0) * (p - c);
  const double len = away.norm();
  if (len > 1e-7 && len >= 0.25 * std::abs(d) && away.dot(g) > 0.7 * len * gn) {
    out->direction = away / len;
  } else {
    out->direction = gn > 0.5 * cell_m_ ? Vector3d(g / gn) : Vector3d::Zero();
  }
  return true;
}

namespace {

struct GridShape {
  Vector3d origin;
  double h;
  Vector3i dims;
  std::size_t count() const { return static_cast<std::size_t>(dims.x()) * dims.y() * dims.z(); }
  std::size_t index(int i, int j, int k) const { return (static_cast<std::size_t>(k) * dims.y() + j) * dims.x() + i; }
  Vector3d position(int i, int j, int k) const { return origin + h * Vector3d(i, j, k); }
  // Node index range [lo, hi] covering the box [a, b] grown by `grow` cells, clamped to the grid.
  void node_range(const Vector3d& a, const Vector3d& b, int grow, Vector3i* lo, Vector3i* hi) const {
    for (int d = 0; d < 3; ++d) {
      (*lo)[d] = std::max(0, static_cast<int>(std::floor((a[d] - origin[d]) / h)) - grow);
      (*hi)[d] = std::min(dims[d] - 1, static_cast<int>(std::ceil((b[d] - origin[d]) / h)) + grow);
    }
  }
};

GridShape make_shape(const Vector3d& lo, const Vector3d& hi, double h) {
  GridShape s;
  s.origin = lo;
  s.h = h;
  for (int d = 0; d < 3; ++d) s.dims[d] = std::max(2, static_cast<int>(std::ceil((hi[d] - lo[d]) / h)) + 1);
  return s;
}

// Closest-feature transform: every node ends with the closest point found on the surface and the
// feature (triangle or ball) it lies on. Seeded exactly in a band around the features, then
// propagated by raster sweeps (forward and backward, 13 half-neighbours each, as in Danielsson's
// vector distance transform). The best neighbour's feature is handed to `refine`, which measures
// it exactly at this node and may improve on it (the mesh walks to adjacent triangles).
struct ClosestFeatures {
  std::vector<double> dist2;
  std::vector<Vector3d> closest;
  std::vector<int> feature;
};

constexpr int kPasses = 1;

template <class Refine>
void propagate(const GridShape& g, ClosestFeatures* cf, Refine refine) {
  std::array<Vector3i, 13> half;
  int n = 0;
  for (int dk = -1; dk <= 0; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        if (dk == 0 && (dj > 0 || (dj == 0 && di >= 0))) continue;
        half[n++] = Vector3i(di, dj, dk);
      }
  const std::ptrdiff_t sx = 1, sy = g.dims.x(), sz = static_cast<std::ptrdiff_t>(g.dims.x()) * g.dims.y();
  auto relax = [&](int i, int j, int k, int sign) {
    const std::size_t self = g.index(i, j, k);
    const bool interior = i > 0 && j > 0 && k > 0 && i < g.dims.x() - 1 && j < g.dims.y() - 1 && k < g.dims.z() - 1;
    const Vector3d x = g.position(i, j, k);
    const int own = cf->feature[self];
    int best_feature = -1;
    double best = cf->dist2[self];
    for (const Vector3i& o : half) {
      if (!interior) {
        const int ni = i + sign * o.x(), nj = j + sign * o.y(), nk = k + sign * o.z();
        if (ni < 0 || nj < 0 || nk < 0 || ni >= g.dims.x() || nj >= g.dims.y() || nk >= g.dims.z()) continue;
      }
      const std::size_t other =
          static_cast<std::size_t>(static_cast<std::ptrdiff_t>(self) + sign * (o.x() * sx + o.y() * sy + o.z() * sz));
      const int f = cf->feature[other];
      if (f < 0 || f == own) continue;
      const double d2 = (x - cf->closest[other]).squaredNorm();
      if (d2 < best) {
        best = d2;
        best_feature = f;
      }
    }
    if (best_feature >= 0) refine(x, best_feature, &cf->dist2[self], &cf->closest[self], &cf->feature[self]);
  };
  for (int pass = 0; pass < kPasses; ++pass) {
    for (int k = 0; k < g.dims.z(); ++k)
      for (int j = 0; j < g.dims.y(); ++j)
        for (int i = 0; i < g.dims.x(); ++i) relax(i, j, k, +1);
    for (int k = g.dims.z() - 1; k >= 0; --k)
      for (int j = g.dims.y() - 1; j >= 0; --j)
        for (int i = g.dims.x() - 1; i >= 0; --i) relax(i, j, k, -1);
  }
}

// For each triangle, the triangles across its three edges (-1 where open).
std::vector<std::array<int, 3>> triangle_neighbours(const TriangleMesh& mesh) {
  std::unordered_map<std::uint64_t, std::pair<int, int>> edge_users;
  edge_users.reserve(mesh.triangles.size() * 3);
  auto key = [](int a, int b) {
    return (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint64_t>(std::max(a, b));
  };
  for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {
    for (int e = 0; e < 3; ++e) {
      auto [it, fresh] = edge_users.try_emplace(key(mesh.triangles[t][e], mesh.triangles[t][(e + 1) % 3]), t, -1);
      if (!fresh) it->second.second = t;
    }
  }
  std::vector<std::array<int, 3>> out(mesh.triangles.size());
  for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {
    for (int e = 0; e < 3; ++e) {
      const auto& users = edge_users[key(mesh.triangles[t][e], mesh.triangles[t][(e + 1) % 3])];
      out[t][e] = users.first == t ? users.second : users.first;
    }
  }
  return out;
}

ClosestFeatures empty_features(const GridShape& g) {
  ClosestFeatures cf;
  cf.dist2.assign(g.count(), std::numeric_limits<double>::infinity());
  cf.closest.assign(g.count(), Vector3d::Zero());
  cf.feature.assign(g.count(), -1);
  return cf;
}

// Inside/outside by ray parity along +z through every (i, j) node column. The ray is shifted by a
// tiny irrational fraction of a cell so that it does not pass exactly through mesh vertices or
// edges that happen to lie on grid lines.
std::vector<char> inside_by_parity(const GridShape& g, const TriangleMesh& mesh) {
  const double ox = 1.234567e-5 * g.h, oy = 2.718281e-5 * g.h;
  std::vector<std::vector<double>> crossings(static_cast<std::size_t>(g.dims.x()) * g.dims.y());
  for (const auto& t : mesh.triangles) {
    const Vector3d& a = mesh.vertices_m[t[0]];
    const Vector3d& b = mesh.vertices_m[t[1]];
    const Vector3d& c = mesh.vertices_m[t[2]];
    Vector3i lo, hi;
    g.node_range(a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c), 0, &lo, &hi);
    for (int j = lo.y(); j <= hi.y(); ++j)
      for (int i = lo.x(); i <= hi.x(); ++i) {
        const double px = g.origin.x() + g.h * i + ox, py = g.origin.y() + g.h * j + oy;
        // Barycentric coordinates of (px, py) in the xy projection.
        const double e0 = (b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x());
        const double e1 = (c.x() - b.x()) * (py - b.y()) - (c.y() - b.y()) * (px - b.x());
        const double e2 = (a.x() - c.x()) * (py - c.y()) - (a.y() - c.y()) * (px - c.x());
        const bool all_pos = e0 > 0 && e1 > 0 && e2 > 0, all_neg = e0 < 0 && e1 < 0 && e2 < 0;
        if (!all_pos && !all_neg) continue;
        const double area = e0 + e1 + e2;
        const double z = (e1 * a.z() + e2 * b.z() + e0 * c.z()) / area;
        crossings[static_cast<std::size_t>(j) * g.dims.x() + i].push_back(z);
      }
  }
  std::vector<char> inside(g.count(), 0);
  for (int j = 0; j < g.dims.y(); ++j)
    for (int i = 0; i < g.dims.x(); ++i) {
      auto& zs = crossings[static_cast<std::size_t>(j) * g.dims.x() + i];
      if (zs.empty()) continue;
      std::sort(zs.begin(), zs.end());
      std::size_t below = 0;
      for (int k = 0; k < g.dims.z(); ++k) {
        const double z = g.origin.z() + g.h * k;
        while (below < zs.size() && zs[below] < z) ++below;
        inside[g.index(i, j, k)] = static_cast<char>(below % 2);
      }
    }
  return inside;
}

}  // namespace

DistanceGrid build_mesh_distance_grid(const TriangleMesh& mesh, double margin_m, double min_cell_m,
                                      std::size_t max_nodes) {
  mesh.validate_closed("build_mesh_distance_grid");
  if (!(margin_m >= 0.0) || !(min_cell_m > 0.0) || max_nodes < 8) {
    throw std::invalid_argument("build_mesh_distance_grid: margin must be >= 0, cell > 0, max_nodes >= 8");
  }
  const Vector3d lo = mesh.min_corner() - Vector3d::Constant(margin_m);
  const Vector3d hi = mesh.max_corner() + Vector3d::Constant(margin_m);
  const Vector3d extent = hi - lo;
  const double h = std::max(min_cell_m, std::cbrt(extent.prod() / static_cast<double>(max_nodes)) * 1.01);
  const GridShape g = make_shape(lo, hi, h);

  const auto& V = mesh.vertices_m;
  const auto& T = mesh.triangles;
  const auto neighbours = triangle_neighbours(mesh);
  // Measures triangle t exactly, then walks to adjacent triangles while they are nearer: a
  // neighbour node's closest triangle is usually next to this node's (faceted curved surfaces).
  auto refine = [&](const Vector3d& x, int t, double* dist2, Vector3d* closest, int* feature) {
    auto measure = [&](int tri, Vector3d* q) {
      *q = closest_point_on_triangle(x, V[T[tri][0]], V[T[tri][1]], V[T[tri][2]]);
      return (x - *q).squaredNorm();
    };
    Vector3d q;
    double d2 = measure(t, &q);
    for (int step = 0; step < 16; ++step) {
      int next = -1;
      for (int a : neighbours[t]) {
        Vector3d qa;
        if (a >= 0 && a != *feature) {
          const double d2a = measure(a, &qa);
          if (d2a < d2 * (1.0 - 1e-12)) {
            d2 = d2a;
            q = qa;
            next = a;
          }
        }
      }
      if (next < 0) break;
      t = next;
    }
    if (d2 < *dist2) {
      *dist2 = d2;
      *closest = q;
      *feature = t;
    }
  };
  ClosestFeatures cf = empty_features(g);
  for (int t = 0; t < static_cast<int>(T.size()); ++t) {
    const Vector3d& a = V[T[t][0]];
    const Vector3d& b = V[T[t][1]];
    const Vector3d& c = V[T[t][2]];
    Vector3i nlo, nhi;
    g.node_range(a.cwiseMin(b).cwiseMin(c), a.cwiseMax(b).cwiseMax(c), 1, &nlo, &nhi);
    for (int k = nlo.z(); k <= nhi.z(); ++k)
      for (int j = nlo.y(); j <= nhi.y(); ++j)
        for (int i = nlo.x(); i <= nhi.x(); ++i) {
          const Vector3d x = g.position(i, j, k);
          const Vector3d q = closest_point_on_triangle(x, a, b, c);
          const double d2 = (x - q).squaredNorm();
          const std::size_t n = g.index(i, j, k);
          if (d2 < cf.dist2[n]) {
            cf.dist2[n] = d2;
            cf.closest[n] = q;
            cf.feature[n] = t;
          }
        }
  }
  propagate(g, &cf, refine);
  const std::vector<char> inside = inside_by_parity(g, mesh);

  DistanceGrid grid;
  grid.origin_m_ = g.origin;
  grid.cell_m_ = g.h;
  grid.dims_ = g.dims;
  grid.nodes_.resize(g.count());
  for (int k = 0; k < g.dims.z(); ++k)
    for (int j = 0; j < g.dims.y(); ++j)
      for (int i = 0; i < g.dims.x(); ++i) {
        const std::size_t n = g.index(i, j, k);
        const double sign = inside[n] ? -1.0 : 1.0;
        const Vector3d& c = cf.closest[n];
        grid.nodes_[n] = {static_cast<float>(sign * std::sqrt(cf.dist2[n])), static_cast<float>(c.x()),
                          static_cast<float>(c.y()), static_cast<float>(c.z())};
      }
  return grid;
}

DistanceGrid build_ball_distance_grid(const std::vector<Vector3d>& centres, double radius_m, const Vector3d& lo,
                                      const Vector3d& hi, double cell_m) {
  if (!(cell_m > 0.0) || !(radius_m >= 0.0) || !((hi - lo).array() > 0.0).all()) {
    throw std::invalid_argument("build_ball_distance_grid: needs cell > 0, radius >= 0 and hi > lo");
  }
  const GridShape g = make_shape(lo, hi, cell_m);
  ClosestFeatures cf = empty_features(g);
  for (int f = 0; f < static_cast<int>(centres.size()); ++f) {
    Vector3i nlo, nhi;
    g.node_range(centres[f], centres[f], 1, &nlo, &nhi);
    for (int k = nlo.z(); k <= nhi.z(); ++k)
      for (int j = nlo.y(); j <= nhi.y(); ++j)
        for (int i = nlo.x(); i <= nhi.x(); ++i) {
          const std::size_t n = g.index(i, j, k);
          const double d2 = (g.position(i, j, k) - centres[f]).squaredNorm();
          if (d2 < cf.dist2[n]) {
            cf.dist2[n] = d2;
            cf.closest[n] = centres[f];
            cf.feature[n] = f;
          }
        }
  }
  propagate(g, &cf, [&](const Vector3d& x, int f, double* dist2, Vector3d* closest, int* feature) {
    const double d2 = (x - centres[f]).squaredNorm();
    if (d2 < *dist2) {
      *dist2 = d2;
      *closest = centres[f];
      *feature = f;
    }
  });

  DistanceGrid grid;
  grid.origin_m_ = g.origin;
  grid.cell_m_ = g.h;
  grid.dims_ = g.dims;
  grid.nodes_.resize(g.count());
  // With no ball at all every node is "infinitely" far: store a distance beyond any range.
  constexpr float kFar = 1e3f;
  for (int k = 0; k < g.dims.z(); ++k)
    for (int j = 0; j < g.dims.y(); ++j)
      for (int i = 0; i < g.dims.x(); ++i) {
        const std::size_t n = g.index(i, j, k);
        if (cf.feature[n] < 0) {
          const Vector3d x = g.position(i, j, k);  // no direction: closest point = itself
          grid.nodes_[n] = {kFar, static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z())};
          continue;
        }
        const Vector3d& c = cf.closest[n];
        grid.nodes_[n] = {static_cast<float>(std::sqrt(cf.dist2[n]) - radius_m), static_cast<float>(c.x()),
                          static_cast<float>(c.y()), static_cast<float>(c.z())};
      }
  return grid;
}

}  // namespace vfix::constraints
