// The teleoperation session's 1 kHz loop in real time: wake-up jitter and body time.
//
//   build/teleop/vfix_bench_loop [seconds]      (default 10 s; prints p50 / p99 / p99.9 / max)
//
// The whole session body runs (devices read, task phase, blended guidance of 20 point fixtures and
// 10 mesh fixtures of 2016-triangle bolts at the slave tool, the transparency layer in
// position-force with the camera-view mapping, the master tank, the in-process channel with the
// slave side's tank), with the simulated Omega 7 and a kinematic slave stepped in the same cycle.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/kinematic_slave.hpp"
#include "vfix/teleop/bilateral_channel.hpp"
#include "vfix/teleop/session.hpp"
#include "vfix/teleop/transparency.hpp"

using namespace vfix;
using Eigen::Vector3d;

int main(int argc, char** argv) {
  const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
  constraints::TaskConfig task = constraints::TaskConfig::defaults();
  constraints::ClassConfig obstacle;
  obstacle.free = obstacle.holding = constraints::Role::kRepel;
  obstacle.profile = task.profile;
  task.classes["obstacle"] = obstacle;
  auto mesh =
      std::make_shared<const constraints::TriangleMesh>(constraints::make_hex_bolt(0.005, 0.0336, 0.017, 0.0064));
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
  core::SnapshotChannel<constraints::FixtureSet> fixtures;
  fixtures.publish(builder.build(parts));

  sim::SimHapticMaster master{sim::SimMasterConfig{}};
  sim::KinematicSlave slave;
  const Vector3d origin(0.48, 0.0, 0.06);
  slave.place(Eigen::Isometry3d(Eigen::Translation3d(origin)));
  teleop::SlaveSide slave_side(slave, teleop::SlaveSideConfig{});
  teleop::InProcessChannel channel(slave_side, 0, 0.0);
  teleop::SessionConfig config;
  config.fixture_timeout_s = 1e9;  // one snapshot for the whole run
  teleop::Session session(master, channel, fixtures, config, &channel);
  teleop::MappingConfig mapping_config;
  mapping_config.position_scale = 2.0;
  const teleop::MasterSlaveMapping mapping(mapping_config, Vector3d::Zero(), origin,
                                           Eigen::AngleAxisd(M_PI, Vector3d::UnitX()).toRotationMatrix());
  teleop::TransparencyLayer transparency(teleop::TransparencyConfig{}, mapping, Eigen::Matrix3d::Identity(), 2.0);
  const auto cycles = static_cast<std::int64_t>(seconds * 1000);
  const teleop::SessionStats stats =
      session.run([&](const teleop::LoopState& s, double dt) { return transparency(s, dt); },
                  [&](std::int64_t k, double dt) {
                    if (k % 2000 == 0) {
                      const double a = 0.37 * static_cast<double>(k / 2000);
                      master.reach({master.read().p_master_handle_m,
                                    Vector3d(0.03 * std::cos(a), 0.03 * std::sin(a), 0.01 * std::sin(2 * a)),
                                    master.time_s(), 1.5});
                    }
                    master.step(dt);
                    channel.cycle();
                    slave.step(dt);
                    return k + 1 < cycles;
                  });
  const teleop::LoopStats& s = stats.loop;
  std::printf("vfix_bench_loop: %lld cycles at 1 kHz, %lld overruns, real-time priority and locked memory: %s%s\n",
              static_cast<long long>(s.cycles), static_cast<long long>(s.overruns),
              s.realtime_granted ? "granted" : "not granted: ", s.warning.c_str());
  std::printf("  wake-up lateness [us]: p50 %.1f  p99 %.1f  p99.9 %.1f  max %.1f\n", s.lateness_p50_s * 1e6,
              s.lateness_p99_s * 1e6, s.lateness_p999_s * 1e6, s.lateness_max_s * 1e6);
  std::printf("  body compute time [us]: p50 %.2f  p99 %.2f  p99.9 %.2f  max %.2f  (target p99 <= 100)\n",
              s.body_p50_s * 1e6, s.body_p99_s * 1e6, s.body_p999_s * 1e6, s.body_max_s * 1e6);
  std::printf(
      "  master tank: min %.3f J, delivered %.3f J, absorbed %.3f J; non-finite commands %lld, stale cycles %lld\n",
      stats.tank_min_J, stats.delivered_J, stats.absorbed_J, static_cast<long long>(stats.nonfinite_commands),
      static_cast<long long>(stats.slave_stale_cycles));
  return 0;
}
