// Cost of the guidance force in the 1 kHz loop, and of building fixtures at perception rate.
//
//   build/constraints/vfix_bench_constraints                    (all cases, median and p99 of 20 repetitions)
//   build/constraints/vfix_bench_constraints --benchmark_filter=Build
//
// Baseline in the same run: FCL's sphere-to-mesh distance, which a grid query replaces.
#include <benchmark/benchmark.h>

#include <octomap/OcTree.h>
#include <algorithm>
#include <chrono>
#include <random>

#include "fcl_reference.hpp"
#include "test_files.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/constraints/occupancy.hpp"

namespace {

using namespace vfix::constraints;
using Eigen::Vector3d;

constexpr int kRepetitions = 20;

double p99(const std::vector<double>& v) {
  std::vector<double> s = v;
  std::sort(s.begin(), s.end());
  return s[std::min(s.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(s.size())))];
}

template <class B>
void with_statistics(B* b) {
  b->Repetitions(kRepetitions)->ReportAggregatesOnly(true)->ComputeStatistics("p99", p99);
}

TriangleMesh bolt_mesh(int segments = 72, int rings = 11) {
  return vfix::constraints::make_hex_bolt(0.005, 0.040, 0.017, 0.0064, segments, rings);
}

TaskConfig task_with_obstacles() {
  TaskConfig t = TaskConfig::defaults();
  ClassConfig obstacle;
  obstacle.free = Role::kRepel;
  obstacle.holding = Role::kRepel;
  obstacle.profile = t.profile;
  t.classes["obstacle"] = obstacle;
  return t;
}

struct Scene {
  PartSet parts;
  std::vector<Vector3d> cloud;  // table top and everything on it, base frame
};

// 20 bolts on a 5 x 4 grid 4 cm apart (point fixtures), optionally 10 meshed obstacles among
// them, on a 0.6 m x 0.4 m table at z = 0.
Scene make_scene(bool with_meshes, const std::shared_ptr<const TriangleMesh>& mesh) {
  Scene s;
  int id = 1;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      Part p;
      p.track_id = id++;
      p.class_name = "bolt";
      p.p_base = Vector3d(0.40 + 0.04 * i, -0.06 + 0.04 * j, 0.0464);
      s.parts.parts.push_back(p);
    }
  if (with_meshes) {
    for (int k = 0; k < 10; ++k) {
      Part p;
      p.track_id = id++;
      p.class_name = "obstacle";
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = Eigen::AngleAxisd(0.3 * k, Vector3d::UnitZ()).toRotationMatrix();
      T.translation() = Vector3d(0.42 + 0.04 * (k % 5), -0.04 + 0.04 * (k / 5) * 2, 0.0);
      p.T_base_part = T;
      p.p_base = T * Vector3d(0, 0, 0.0464);
      p.mesh = mesh;
      s.parts.parts.push_back(p);
    }
  }
  for (double x = 0.25; x < 0.85; x += 0.004)
    for (double y = -0.2; y < 0.2; y += 0.004) s.cloud.emplace_back(x, y, 0.0);
  for (const Part& p : s.parts.parts) {  // cylinders of points where the parts stand
    for (double z = 0.0; z <= p.p_base.z(); z += 0.003)
      for (double a = 0.0; a < 2 * M_PI; a += 0.4)
        s.cloud.emplace_back(p.p_base.x() + 0.005 * std::cos(a), p.p_base.y() + 0.005 * std::sin(a), z);
  }
  for (double x = 0.70; x < 0.76; x += 0.003)  // a box that is no part
    for (double y = 0.05; y < 0.11; y += 0.003) s.cloud.emplace_back(x, y, 0.05);
  return s;
}

std::vector<Vector3d> tool_positions() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> x(0.36, 0.62), y(-0.10, 0.10), z(0.01, 0.10);
  std::vector<Vector3d> out(4096);
  for (auto& p : out) p = Vector3d(x(rng), y(rng), z(rng));
  return out;
}

void run_force(benchmark::State& state, const FixtureSet& set) {
  const auto positions = tool_positions();
  std::size_t i = 0;
  const TaskState phase = TaskState::holding(1);  // the most terms active: bolts repel, meshes repel
  for (auto _ : state) {
    benchmark::DoNotOptimize(set.force(positions[i++ & 4095], phase));
  }
}

void BM_Force_20Points(benchmark::State& state) {
  FixtureSetBuilder b(task_with_obstacles());
  const auto set = b.build(make_scene(false, nullptr).parts);
  run_force(state, *set);
}

void BM_Force_20Points_10Meshes(benchmark::State& state) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt_mesh());
  FixtureSetBuilder b(task_with_obstacles());
  const auto set = b.build(make_scene(true, mesh).parts);
  run_force(state, *set);
}

std::shared_ptr<const FixtureSet> full_scene(std::size_t* leaves) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt_mesh());
  const Scene s = make_scene(true, mesh);
  const auto tree = build_occupancy_tree(s.cloud, Vector3d(0.55, 0.0, 0.5), 0.005);
  *leaves = occupied_voxel_centres(*tree).size();
  FixtureSetBuilder b(task_with_obstacles());
  return b.build(s.parts, tree.get());
}

void BM_Force_20Points_10Meshes_Occupancy(benchmark::State& state) {
  std::size_t leaves = 0;
  const auto set = full_scene(&leaves);
  if (!set->has_occupancy()) state.SkipWithError("no occupancy fixture");
  state.counters["occupied_voxels"] = static_cast<double>(leaves);
  run_force(state, *set);
}

// Per-call latency of the full case, each call timed alone (clock overhead included).
void BM_ForceLatency_Full(benchmark::State& state) {
  std::size_t leaves = 0;
  const auto set = full_scene(&leaves);
  const auto positions = tool_positions();
  std::vector<double> ns;
  ns.reserve(1 << 20);
  std::size_t i = 0;
  const TaskState phase = TaskState::holding(1);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(set->force(positions[i++ & 4095], phase));
    const auto t1 = std::chrono::steady_clock::now();
    if (ns.size() < ns.capacity()) ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
  }
  std::sort(ns.begin(), ns.end());
  if (ns.empty()) return;
  state.counters["p50_ns"] = ns[ns.size() / 2];
  state.counters["p99_ns"] = ns[static_cast<std::size_t>(0.99 * static_cast<double>(ns.size()))];
  state.counters["max_ns"] = ns.back();
}

// One mesh fixture of growing triangle count: the query time must not grow.
void BM_Force_OneMesh_Triangles(benchmark::State& state) {
  const int segments = static_cast<int>(state.range(0));
  auto mesh = std::make_shared<const TriangleMesh>(bolt_mesh(segments, segments / 6));
  PartSet parts;
  Part p;
  p.track_id = 1;
  p.class_name = "obstacle";
  p.T_base_part = Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, 0.0));
  p.p_base = *p.T_base_part * Vector3d(0, 0, 0.0464);
  p.mesh = mesh;
  parts.parts = {p};
  FixtureSetBuilder b(task_with_obstacles());
  const auto set = b.build(parts);
  state.counters["triangles"] = static_cast<double>(mesh->triangles.size());
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.02);
  std::vector<Vector3d> positions(4096);
  for (auto& q : positions) q = Vector3d(0.5 + n(rng), n(rng), 0.03 + n(rng));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(set->force(positions[i++ & 4095], TaskState::free()));
}

// Baseline: what one FCL sphere-to-mesh distance costs (the 1 kHz loop must not do this).
void BM_Baseline_FclSphereMeshDistance(benchmark::State& state) {
  const int segments = static_cast<int>(state.range(0));
  const TriangleMesh mesh = bolt_mesh(segments, segments / 6);
  const vfix::test::FclMesh fcl_mesh(mesh);
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.02);
  std::vector<Vector3d> positions(1024);
  for (auto& q : positions) q = Vector3d(0.02 + std::abs(n(rng)), n(rng), 0.03 + n(rng));
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(fcl_mesh.distance(positions[i++ & 1023]));
}

// Building one bolt's fixture (what perception pays when a new mesh appears).
void BM_BuildMeshFixture(benchmark::State& state) {
  const TriangleMesh mesh = bolt_mesh();
  const TaskConfig t = TaskConfig::defaults();
  std::size_t nodes = 0;
  for (auto _ : state) {
    // As FixtureSetBuilder builds it.
    const MeshDistanceField field(mesh, t.tool_radius_m + t.profile.range_m, t.tool_radius_m + 0.002);
    nodes = field.fine().node_count() + field.coarse().node_count();
    benchmark::DoNotOptimize(nodes);
  }
  state.counters["triangles"] = static_cast<double>(mesh.triangles.size());
  state.counters["grid_nodes"] = static_cast<double>(nodes);
}

// Building the occupancy fixture of the table scene from its octree.
void BM_BuildOccupancyFixture(benchmark::State& state) {
  auto mesh = std::make_shared<const TriangleMesh>(bolt_mesh());
  const Scene s = make_scene(true, mesh);
  const auto tree = build_occupancy_tree(s.cloud, Vector3d(0.55, 0.0, 0.5), 0.005);
  const TaskConfig t = TaskConfig::defaults();
  for (auto _ : state) {
    std::vector<OccupancyExclusion> exclusions;
    for (const Part& p : s.parts.parts)
      exclusions.push_back({p.p_base, t.occupancy.exclusion_radius_m, t.occupancy.exclusion_above_m});
    benchmark::DoNotOptimize(
        build_occupancy_grid(*tree, exclusions, t.occupancy, t.tool_radius_m + t.occupancy.profile.range_m + 0.005));
  }
  state.counters["occupied_voxels"] = static_cast<double>(occupied_voxel_centres(*tree).size());
}

}  // namespace

BENCHMARK(BM_Force_20Points)->Apply([](auto* b) { with_statistics(b); });
BENCHMARK(BM_Force_20Points_10Meshes)->Apply([](auto* b) { with_statistics(b); });
BENCHMARK(BM_Force_20Points_10Meshes_Occupancy)->Apply([](auto* b) { with_statistics(b); });
BENCHMARK(BM_ForceLatency_Full)->Iterations(200000);
BENCHMARK(BM_Force_OneMesh_Triangles)->Arg(36)->Arg(72)->Arg(144)->Apply([](auto* b) { with_statistics(b); });
BENCHMARK(BM_Baseline_FclSphereMeshDistance)->Arg(72)->Arg(144)->Apply([](auto* b) {
  b->Repetitions(5)->ReportAggregatesOnly(true)->ComputeStatistics("p99", p99);
});
BENCHMARK(BM_BuildMeshFixture)->Unit(benchmark::kMillisecond)->Apply([](auto* b) {
  b->Repetitions(10)->ReportAggregatesOnly(true)->ComputeStatistics("p99", p99);
});
BENCHMARK(BM_BuildOccupancyFixture)->Unit(benchmark::kMillisecond)->Apply([](auto* b) {
  b->Repetitions(5)->ReportAggregatesOnly(true)->ComputeStatistics("p99", p99);
});

BENCHMARK_MAIN();
