// The 1 kHz loop with the guidance computation it will run: wake-up jitter and body time.
//
//   build/teleop/vfix_bench_loop [seconds]      (default 10 s; prints p50 / p99 / p99.9 / max)
//
// Body: the phase tracker and the blended guidance force of 20 point fixtures and 10 mesh fixtures
// (2016-triangle bolts) at a moving tool, through the master's energy tank.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/constraints/task_phase.hpp"
#include "vfix/teleop/energy_tank.hpp"
#include "vfix/teleop/realtime_loop.hpp"

using namespace vfix;
using Eigen::Vector3d;

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  constraints::TaskConfig task = constraints::TaskConfig::defaults();
  constraints::ClassConfig obstacle;
  obstacle.free = obstacle.holding = constraints::Role::kRepel;
  obstacle.profile = task.profile;
  task.classes["obstacle"] = obstacle;
  auto mesh = std::make_shared<const constraints::TriangleMesh>(constraints::make_hex_bolt(0.005, 0.0336, 0.017, 0.0064));
  constraints::PartSet parts;
  int id = 1;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j) {
      constraints::Part p;
      p.track_id = id++;
      p.class_name = "bolt";
      p.p_base = Vector3d(0.40 + 0.04 * i, -0.06 + 0.04 * j, 0.04);
      parts.parts.push_back(p);
    }
  for (int k = 0; k < 10; ++k) {
    constraints::Part p;
    p.track_id = id++;
    p.class_name = "obstacle";
    p.T_base_part = Eigen::Isometry3d(Eigen::Translation3d(0.42 + 0.04 * (k % 5), -0.04 + 0.08 * (k / 5), 0.0));
    p.p_base = *p.T_base_part * Vector3d(0, 0, 0.04);
    p.mesh = mesh;
    parts.parts.push_back(p);
  }
  constraints::FixtureSetBuilder builder(task);
  const auto fixtures = builder.build(parts);
  constraints::TaskPhaseTracker phase(task.capture_radius_m, task.blend_time_s);
  teleop::EnergyTank tank(teleop::TankConfig{});

  teleop::LoopConfig config;
  teleop::RealtimeLoop loop(config);
  const auto cycles = static_cast<std::int64_t>(seconds * 1000);
  Vector3d sink = Vector3d::Zero();
  const teleop::LoopStats s = loop.run([&](std::int64_t k, double dt) {
    const double t = k * dt;
    const Vector3d tool(0.48 + 0.06 * std::sin(0.7 * t), 0.05 * std::sin(1.1 * t), 0.05 + 0.01 * std::sin(2.3 * t));
    phase.update(dt, std::fmod(t, 4.0) > 2.0, tool, *fixtures);
    tank.exchange(tool);
    sink += tank.limit(phase.force(tool, *fixtures));
    return k + 1 < cycles;
  });
  std::printf("vfix_bench_loop: %lld cycles at 1 kHz, %lld overruns, real-time priority and locked memory: %s%s\n",
              static_cast<long long>(s.cycles), static_cast<long long>(s.overruns), s.realtime_granted ? "granted" : "not granted: ",
              s.warning.c_str());
  std::printf("  wake-up lateness [us]: p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f\n", s.lateness_p50 * 1e6, s.lateness_p99 * 1e6,
              s.lateness_p999 * 1e6, s.lateness_max * 1e6);
  std::printf("  body compute time [us]: p50 %.2f  p99 %.2f  p99.9 %.2f  max %.2f  (target p99 <= 100)\n", s.body_p50 * 1e6,
              s.body_p99 * 1e6, s.body_p999 * 1e6, s.body_max * 1e6);
  std::printf("  (checksum %.3f)\n", sink.norm());
  return 0;
}
