#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "fcl_reference.hpp"
#include "test_files.hpp"
#include "vfix/constraints/distance_grid.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/mesh_distance_field.hpp"
#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::constraints {
namespace {

using Eigen::Vector3d;

// An M10-like bolt: shank radius 5 mm, 40 mm long, head 17 mm across flats, 6.4 mm high.
TriangleMesh bolt() { return make_hex_bolt(0.005, 0.040, 0.017, 0.0064); }

// The bolt's solid, analytically (the shank's 72 facets are within 5 um of the circle).
bool inside_bolt(const Vector3d& p) {
  const double r = std::hypot(p.x(), p.y());
  if (p.z() > 0.0 && p.z() < 0.040) return r < 0.005;
  if (p.z() < 0.040 || p.z() > 0.0464) return false;
  const double th = std::atan2(p.y(), p.x());
  const double sector = std::fmod(th + 2 * M_PI + M_PI / 6.0, M_PI / 3.0) - M_PI / 6.0;
  return r * std::cos(sector) < 0.0085;
}

double brute_force_distance(const TriangleMesh& m, const Vector3d& p) {
  double best = 1e9;
  for (const auto& t : m.triangles) {
    best = std::min(
        best, (p - closest_point_on_triangle(p, m.vertices_m[t[0]], m.vertices_m[t[1]], m.vertices_m[t[2]])).norm());
  }
  return best;
}

std::string temp_path(const std::string& name) { return test::write_temp_file(name, ""); }

TEST(Meshes, SyntheticBoltIsClosedWithAboutTwoThousandTriangles) {
  const TriangleMesh m = bolt();
  EXPECT_EQ(m.triangles.size(), 2016u);
  EXPECT_EQ(m.open_edge_count(), 0u);
  EXPECT_NO_THROW(m.validate_closed("bolt"));
}

// The enclosed volume by the divergence theorem: positive only when every face points outwards.
double enclosed_volume(const TriangleMesh& m) {
  double v = 0;
  for (const auto& t : m.triangles) v += m.vertices_m[t[0]].dot(m.vertices_m[t[1]].cross(m.vertices_m[t[2]])) / 6.0;
  return v;
}

// The area of the 72-gon a circle of radius r becomes, and of a hexagon w across flats.
double polygon_area(double r) { return 36.0 * r * r * std::sin(2.0 * M_PI / 72.0); }
double hexagon_area(double w) { return std::sqrt(3.0) / 2.0 * w * w; }

TEST(Meshes, FlangeSocketCapAndThreadedBoltsAreClosedWithTheirVolume) {
  BoltShape flange;  // M8 flange bolt: 13 mm across flats, an 8.5 mm flange 1.5 mm thick, 8 mm head
  flange.head = BoltShape::Head::kFlange;
  flange.shank_radius_m = 0.004;
  flange.shank_length_m = 0.03;
  flange.head_width_m = 0.013;
  flange.head_height_m = 0.008;
  flange.flange_radius_m = 0.0085;
  flange.flange_thickness_m = 0.0015;
  BoltShape socket;  // M10 socket cap: a 16 mm round head 10 mm high, an 8 mm socket 5 mm deep
  socket.head = BoltShape::Head::kSocketCap;
  socket.shank_radius_m = 0.005;
  socket.shank_length_m = 0.04;
  socket.head_width_m = 0.016;
  socket.head_height_m = 0.010;
  socket.socket_across_flats_m = 0.008;
  socket.socket_depth_m = 0.005;
  BoltShape threaded;  // an M10 hex bolt threaded 1.5 mm pitch, 0.9 mm deep
  threaded.thread_pitch_m = 0.0015;
  threaded.thread_depth_m = 0.0009;
  const struct Case {
    const char* name;
    BoltShape shape;
    double volume_m3;
  } cases[] = {
      {"flange", flange,
       polygon_area(0.004) * 0.03 + polygon_area(0.0085) * 0.0015 + hexagon_area(0.013) * (0.008 - 0.0015)},
      {"socket cap", socket, polygon_area(0.005) * 0.04 + polygon_area(0.008) * 0.010 - hexagon_area(0.008) * 0.005},
      // A V thread: over a turn the radius runs evenly from crest to root, so the mean of r^2 is
      // r^2 - r d + d^2 / 3.
      {"threaded", threaded,
       polygon_area(1.0) * (0.005 * 0.005 - 0.005 * 0.0009 + 0.0009 * 0.0009 / 3.0) * 0.04 +
           hexagon_area(0.016) * 0.0064},
  };
  for (const Case& c : cases) {
    const TriangleMesh m = make_bolt(c.shape);
    EXPECT_EQ(m.open_edge_count(), 0u) << c.name;
    EXPECT_NEAR(enclosed_volume(m), c.volume_m3, 0.003 * c.volume_m3) << c.name;
    EXPECT_NEAR(m.max_corner().z(), c.shape.shank_length_m + c.shape.head_height_m, 1e-12) << c.name;
  }
  // The socket is empty: its centre lies outside the solid, the head's material beside it inside.
  const MeshDistanceField field(make_bolt(socket), 0.03, 0.01);
  GridSample in_socket, in_head;
  ASSERT_TRUE(field.sample({0.0, 0.0, 0.04 + 0.010 - 0.0025}, &in_socket));
  ASSERT_TRUE(field.sample({0.0065, 0.0, 0.045}, &in_head));
  EXPECT_GT(in_socket.distance_m, 0.002);
  EXPECT_LT(in_head.distance_m, 0.0);
  // A threaded shank's radius spans the thread: crest and root both on the surface.
  const TriangleMesh t = make_bolt(threaded);
  double r_min = 1, r_max = 0;
  for (const Vector3d& v : t.vertices_m)
    if (v.z() > 0.001 && v.z() < 0.039) {
      const double r = std::hypot(v.x(), v.y());
      r_min = std::min(r_min, r);
      r_max = std::max(r_max, r);
    }
  EXPECT_NEAR(r_max, 0.005, 2e-5);
  EXPECT_NEAR(r_min, 0.005 - 0.0009, 2e-5);
  BoltShape bad = socket;
  bad.socket_depth_m = 0.011;
  EXPECT_THROW(make_bolt(bad), std::invalid_argument);
  bad = flange;
  bad.flange_radius_m = 0.006;
  EXPECT_THROW(make_bolt(bad), std::invalid_argument);
}

TEST(Meshes, RoundTripThroughStlPlyAndObj) {
  for (const char* ext : {"stl", "ply", "obj"}) {
    const std::string path = temp_path(std::string("bolt.") + ext);
    save_triangle_mesh(bolt(), path);
    const TriangleMesh loaded = load_triangle_mesh(path);
    EXPECT_EQ(loaded.triangles.size(), 2016u) << ext;
    EXPECT_EQ(loaded.open_edge_count(), 0u) << ext << ": identical vertices are welded";
    EXPECT_NEAR(loaded.max_corner().z(), 0.0464, 1e-6) << ext;
    const TriangleMesh mm = load_triangle_mesh(path, 1000.0);
    EXPECT_NEAR(mm.max_corner().z(), 46.4, 1e-3) << ext;
  }
  EXPECT_THROW(save_triangle_mesh(bolt(), temp_path("bolt.xyz")), std::runtime_error);
}

TEST(Meshes, BlockWithHoleIsClosedAndHollowWhereTheHoleIs) {
  const TriangleMesh block = make_block_with_hole(0.06, 0.04, 0.03, 0.006, 0.02);
  EXPECT_EQ(block.open_edge_count(), 0u);
  EXPECT_NEAR(block.max_corner().x(), 0.03, 1e-12) << "corners kept";
  EXPECT_NEAR(block.max_corner().y(), 0.02, 1e-12);
  const MeshDistanceField field(block, 0.05, 0.012);
  GridSample s;
  ASSERT_TRUE(field.sample({0.0, 0.0, 0.02}, &s));  // in the hole, 6 mm from its wall
  // On the hole's axis the distance has a ridge that 2 mm cells round down (towards more repulsion).
  EXPECT_GT(s.distance_m, 0.004);
  EXPECT_LE(s.distance_m, 0.006 + 1e-4);
  ASSERT_TRUE(field.sample({0.02, 0.0, 0.015}, &s));  // in the material
  EXPECT_LT(s.distance_m, -0.004);
}

TEST(Meshes, MissingOrCorruptFilesAreClearErrors) {
  try {
    load_triangle_mesh("/nonexistent/bolt.stl");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/bolt.stl"), std::string::npos) << e.what();
  }
  const std::string corrupt =
      test::write_temp_file("corrupt.stl", "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0\n");
  EXPECT_THROW(load_triangle_mesh(corrupt), std::runtime_error);
  TriangleMesh open = make_box(0.01, 0.01, 0.01);
  open.triangles.pop_back();
  try {
    open.validate_closed("open box");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not closed"), std::string::npos) << e.what();
  }
}

TEST(MeshDistanceField, MatchesFclOutsideTheMesh) {
  const TriangleMesh m = bolt();
  const MeshDistanceField field(m, 0.07, 0.012);
  const DistanceGrid& grid = field.coarse();
  const test::FclMesh fcl_mesh(m);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> distance_error, direction_cos;
  while (distance_error.size() < 1000) {
    const Vector3d p =
        grid.origin_m() + (grid.max_corner_m() - grid.origin_m()).cwiseProduct(Vector3d(u(rng), u(rng), u(rng)));
    const auto ref = fcl_mesh.distance(p);
    // FCL's distance from a point inside is unsigned: outside points only.
    if (inside_bolt(p) || ref.distance_m < 0.002 || ref.distance_m > 0.07) continue;
    GridSample s;
    ASSERT_TRUE(field.sample(p, &s));
    distance_error.push_back(std::abs(s.distance_m - ref.distance_m));
    direction_cos.push_back(s.direction.dot((p - ref.nearest_m).normalized()));
  }
  std::sort(distance_error.begin(), distance_error.end());
  std::sort(direction_cos.begin(), direction_cos.end());
  // Measured: median 0.07 mm, 95th percentile 0.14 mm, max 0.35 mm (coarse cell ~6 mm); against
  // lambda = 20 mm that is a force error under 2% of K anywhere.
  EXPECT_LT(distance_error[500], 1e-4) << "median |field - FCL|";
  EXPECT_LT(distance_error[950], 2.5e-4) << "95th percentile";
  EXPECT_LT(distance_error.back(), 6e-4) << "max";
  // The true direction jumps across medial surfaces (e.g. between shank and head); the grid's is
  // smooth there, so a few samples differ by up to half that jump, none points the wrong way.
  EXPECT_GT(direction_cos[500], 0.9999);
  EXPECT_GT(direction_cos[50], 0.99) << "5th percentile";
  EXPECT_GT(direction_cos.front(), 0.7);
}

TEST(MeshDistanceGrid, NodesAreExactDistances) {
  const TriangleMesh m = bolt();
  const DistanceGrid grid = build_mesh_distance_grid(m, 0.03);
  std::mt19937 rng(5);
  double worst = 0.0;
  int wrong = 0;
  for (int n = 0; n < 2000; ++n) {
    const int i = rng() % grid.dims().x(), j = rng() % grid.dims().y(), k = rng() % grid.dims().z();
    const Vector3d p = grid.node_position_m(i, j, k);
    const double err = std::abs(std::abs(grid.node_distance_m(i, j, k)) - brute_force_distance(m, p));
    worst = std::max(worst, err);
    if (err > 2e-6) ++wrong;  // float storage: ~1e-8 m
  }
  // The sweep hands each node its neighbours' closest triangles and walks the mesh from there; it
  // finds the true closest triangle almost everywhere, and a near-closest one elsewhere.
  EXPECT_LT(wrong, 2000 / 20) << "more than 5% of nodes are not exact";
  EXPECT_LT(worst, 1e-4) << "node error above 0.1 mm";
}

TEST(MeshDistanceField, IsNegativeInsideAndPointsOut) {
  const TriangleMesh m = bolt();
  const MeshDistanceField grid(m, 0.09, 0.012);
  GridSample s;
  ASSERT_TRUE(grid.sample({0.001, 0.002, 0.02}, &s));  // in the shank, 4 mm from its side
  EXPECT_LT(s.distance_m, -0.002) << "true -2.76 mm";
  ASSERT_TRUE(grid.sample({0.0, 0.0, 0.0445}, &s));  // in the head, 1.9 mm below its top
  EXPECT_NEAR(s.distance_m, -0.0019, 0.0006);
  EXPECT_GT(s.direction.z(), 0.9) << "out through the top";
  ASSERT_TRUE(grid.sample({0.02, 0.0, 0.02}, &s));  // outside, 15 mm from the shank
  EXPECT_NEAR(s.distance_m, 0.015, 0.0003);
  // Around the shank's inside, the direction is radial: the fine grid resolves a 10 mm shank.
  for (double a = 0.0; a < 2 * M_PI; a += 0.3) {
    const Vector3d radial(std::cos(a), std::sin(a), 0.0);
    ASSERT_TRUE(grid.sample(Vector3d(0, 0, 0.015) + 0.003 * radial, &s));
    EXPECT_NEAR(s.distance_m, -0.002, 0.0003) << a;
    EXPECT_GT(s.direction.dot(radial), 0.95) << a;
  }
}

TEST(MeshDistanceField, IsContinuousAcrossTheFineGridsEdge) {
  const TriangleMesh m = bolt();
  const MeshDistanceField field(m, 0.09, 0.012);
  // Walk outwards along x through the fine grid's boundary in small steps.
  GridSample prev, s;
  ASSERT_TRUE(field.sample({0.0, 0.001, 0.02}, &prev));
  double largest = 0.0;
  for (double x = 0.0; x < 0.06; x += 1e-5) {
    ASSERT_TRUE(field.sample({x, 0.001, 0.02}, &s));
    largest = std::max(largest, std::abs(s.distance_m - prev.distance_m));
    prev = s;
  }
  EXPECT_LT(largest, 5e-5) << "a 10 um step changes the distance by at most a few times 10 um";
}

TEST(MeshDistanceGrid, BoxDistancesAreExactOnFaces) {
  const TriangleMesh box = make_box(0.04, 0.03, 0.02);
  const DistanceGrid grid = build_mesh_distance_grid(box, 0.02);
  GridSample s;
  ASSERT_TRUE(grid.sample({0.0, 0.0, 0.02}, &s));
  EXPECT_NEAR(s.distance_m, 0.01, 1e-5);
  ASSERT_TRUE(grid.sample({0.005, 0.001, 0.0}, &s));
  EXPECT_NEAR(s.distance_m, -0.01, 1e-3) << "box centre region: 10 mm from top and bottom";
}

Part bolt_part(int id, const std::string& cls, const Eigen::Isometry3d& T_base_part,
               const std::shared_ptr<const TriangleMesh>& mesh) {
  Part p;
  p.track_id = id;
  p.class_name = cls;
  p.T_base_part = T_base_part;
  p.p_base = T_base_part * Vector3d(0, 0, 0.0464);
  p.mesh = mesh;
  return p;
}

TEST(MeshFixture, RepelsAlongTheNearestPointDirectionInTheBaseFrame) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt());
  Eigen::Isometry3d T_base_part = Eigen::Isometry3d::Identity();
  T_base_part.linear() = Eigen::AngleAxisd(0.7, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_base_part.translation() = Vector3d(0.5, -0.1, 0.02);
  PartSet s;
  s.parts = {bolt_part(1, "bolt", T_base_part, mesh)};
  FixtureSetBuilder builder(TaskConfig::defaults());
  const auto set = builder.build(s);
  const test::FclMesh fcl_mesh(*mesh);
  const ExponentialProfile surface = [] {
    auto p = TaskConfig::defaults().profile;
    p.core_radius_m = 0.0;
    return p;
  }();
  const double tool = TaskConfig::defaults().tool_radius_m;
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> magnitude_error, direction_cos;
  while (magnitude_error.size() < 400) {
    const Vector3d p_part = Vector3d(0, 0, 0.02) + 0.04 * Vector3d(n(rng), n(rng), n(rng));
    const auto ref = fcl_mesh.distance(p_part);
    if (ref.distance_m < tool + 0.001 || ref.distance_m > tool + 0.06) continue;
    const Vector3d p_base = T_base_part * p_part;
    // Holding another part: bolts repel, through their mesh.
    const Vector3d f = set->unsaturated_force(p_base, TaskState::holding(42));
    const Vector3d expected_dir = T_base_part.linear() * (p_part - ref.nearest_m).normalized();
    const double expected_mag = surface.magnitude(ref.distance_m - tool);
    magnitude_error.push_back(std::abs(f.norm() - expected_mag) / surface.gain_N);
    direction_cos.push_back(expected_mag > 0.05 ? f.normalized().dot(expected_dir) : 1.0);
  }
  std::sort(magnitude_error.begin(), magnitude_error.end());
  std::sort(direction_cos.begin(), direction_cos.end());
  EXPECT_LT(magnitude_error[200], 0.002) << "median error, share of K";
  EXPECT_LT(magnitude_error[380], 0.01) << "95th percentile";
  EXPECT_LT(magnitude_error.back(), 0.05);
  EXPECT_GT(direction_cos[200], 0.9999);
  EXPECT_GT(direction_cos[20], 0.99);
  EXPECT_GT(direction_cos.front(), 0.7);
}

TEST(MeshFixture, InsideTheMeshTheForcePushesOut) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt());
  PartSet s;
  s.parts = {bolt_part(1, "bolt", Eigen::Isometry3d::Identity(), mesh)};
  FixtureSetBuilder builder(TaskConfig::defaults());
  const auto set = builder.build(s);
  const double K = TaskConfig::defaults().profile.gain_N;
  // Points inside the shank: force roughly radial, full strength (the sphere penetrates).
  for (double a = 0.0; a < 2 * M_PI; a += 0.5) {
    const Vector3d p(0.003 * std::cos(a), 0.003 * std::sin(a), 0.015);
    const Vector3d f = set->force(p, TaskState::holding(42));
    EXPECT_NEAR(f.norm(), K, 1e-9) << "inside at angle " << a;
    EXPECT_GT(f.normalized().dot(Vector3d(std::cos(a), std::sin(a), 0.0)), 0.9);
  }
  // On the axis, where every direction is as good, the force still pushes (not zero).
  EXPECT_NEAR(set->force({0.0, 0.0, 0.02}, TaskState::holding(42)).norm(), K, 1e-9);
}

TEST(MeshFixture, AttractingPartsWithMeshesStillAttractToTheirPoint) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt());
  PartSet s;
  s.parts = {bolt_part(1, "bolt", Eigen::Isometry3d::Identity(), mesh)};
  FixtureSetBuilder builder(TaskConfig::defaults());
  const auto set = builder.build(s);
  const Vector3d above = s.parts[0].p_base + Vector3d(0, 0, 0.01);
  EXPECT_LT(set->force(above, TaskState::free()).z(), -0.5) << "free: the bolt top pulls the tool down";
  EXPECT_GT(set->force(above, TaskState::holding(42)).z(), 0.5) << "holding another: the mesh pushes up";
}

TEST(MeshFixture, GridsAreBuiltOncePerMesh) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt());
  FixtureSetBuilder builder(TaskConfig::defaults());
  PartSet s;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  s.parts = {bolt_part(1, "bolt", T, mesh)};
  T.translation().x() = 0.05;
  s.parts.push_back(bolt_part(2, "bolt", T, mesh));
  const auto a = builder.build(s);
  const auto b = builder.build(s);
  EXPECT_EQ(builder.cached_mesh_fields(), 1u);
  EXPECT_EQ(a->fixtures()[0].sdf_part, b->fixtures()[1].sdf_part);
}

TEST(MeshFixture, BadMeshPartsAreRejected) {
  FixtureSetBuilder builder(TaskConfig::defaults());
  PartSet s;
  Part p = bolt_part(1, "bolt", Eigen::Isometry3d::Identity(), std::make_shared<const TriangleMesh>(bolt()));
  p.T_base_part.reset();
  s.parts = {p};
  EXPECT_THROW(builder.build(s), std::invalid_argument);
  TriangleMesh open = bolt();
  open.triangles.resize(100);
  s.parts = {bolt_part(1, "bolt", Eigen::Isometry3d::Identity(), std::make_shared<const TriangleMesh>(open))};
  EXPECT_THROW(builder.build(s), std::invalid_argument);
}

}  // namespace
}  // namespace vfix::constraints
