// The session's safety rules, in lockstep against the simulated master and a kinematic slave.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/kinematic_slave.hpp"
#include "vfix/teleop/session.hpp"

namespace vfix::teleop {
namespace {

using Eigen::Vector3d;

struct Rig {
  sim::SimHapticMaster master{sim::SimMasterConfig{}};
  sim::KinematicSlave slave;
  core::SnapshotChannel<constraints::FixtureSet> fixtures;
  constraints::FixtureSetBuilder builder{constraints::TaskConfig::defaults()};
  SessionConfig config;
  Rig() {
    config.loop.lockstep = true;
    config.force_ramp_s = 0;  // forces from the first cycle (the ramp has a test of its own)
    slave.place(Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, 0.1)));
  }
  void publish_bolt_below_tool() {
    constraints::PartSet parts;
    constraints::Part bolt;
    bolt.track_id = 1;
    bolt.class_name = "bolt";
    bolt.p_base = Vector3d(0.5, 0.0, 0.085);  // 15 mm under the tool: it pulls down
    parts.parts.push_back(bolt);
    fixtures.publish(builder.build(parts));
  }
};

// The transparency layer of these tests: the slave follows the master 1:1 around its start pose,
// the operator feels the guidance force (master and base axes aligned here).
LoopCommand follow(const LoopState& s, const Vector3d& extra = Vector3d::Zero()) {
  LoopCommand c;
  c.T_base_tool_desired = Eigen::Isometry3d(Eigen::Translation3d(Vector3d(0.5, 0.0, 0.1) + s.master.p_master_handle_m));
  c.F_master_N = s.F_vf_base_N + extra;
  return c;
}

TEST(Session, GuidanceReachesTheOperator) {
  Rig rig;
  rig.publish_bolt_below_tool();
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double fz_at_500 = 0;  // after the guidance's ramp-in (0.4 s)
  const SessionStats stats = session.run([&](const LoopState& s, double) { return follow(s); },
                                         [&](std::int64_t k, double dt) {
                                           rig.master.step(dt);
                                           rig.slave.step(dt);
                                           if (k % 33 == 0) rig.publish_bolt_below_tool();
                                           if (k == 500) fz_at_500 = rig.master.applied_force().z();
                                           return k < 600;
                                         });
  EXPECT_LT(fz_at_500, -0.5) << "the bolt below pulls the handle down";
  EXPECT_EQ(stats.nonfinite_commands, 0);
  EXPECT_EQ(stats.slave_stale_cycles, 0);
  EXPECT_GE(stats.tank_min_J, rig.config.master_tank.min_J - 1e-3);
}

TEST(Session, ASilentSlaveZeroesTheMasterForceWithin10ms) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  int first_zero = -1;
  session.run([&](const LoopState& s, double) { return follow(s, Vector3d(2.0, 0, 0)); },
              [&](std::int64_t k, double dt) {
                rig.master.step(dt);
                rig.slave.step(dt);
                if (k == 200) rig.slave.set_answering(false);
                if (k > 200 && first_zero < 0 && session.last_master_force().norm() == 0.0)
                  first_zero = static_cast<int>(k);
                if (k == 150) {
                  EXPECT_GT(session.last_master_force().x(), 1.0) << "force flows while the slave answers";
                }
                return k < 400;
              });
  ASSERT_GT(first_zero, 200);
  EXPECT_LE(first_zero - 200, 10) << "cycles of 1 ms";
}

TEST(Session, TheMasterForceIsRampedInAtStart) {
  Rig rig;
  rig.config.force_ramp_s = 0.5;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double at_100 = 0, at_600 = 0, largest_step = 0, last = 0;
  session.run([&](const LoopState& s, double) { return follow(s, Vector3d(4.0, 0, 0)); },
              [&](std::int64_t k, double dt) {
                rig.master.step(dt);
                rig.slave.step(dt);
                const double f = session.last_master_force().x();
                if (k == 101) at_100 = f;  // the force of cycle 100
                if (k == 601) at_600 = f;
                largest_step = std::max(largest_step, std::abs(f - last));
                last = f;
                return k < 700;
              });
  EXPECT_NEAR(at_100, 4.0 * 0.1 / 0.5, 0.05);
  EXPECT_NEAR(at_600, 4.0, 1e-9);
  EXPECT_LT(largest_step, 0.05) << "no step at start";
}

TEST(Session, NonFiniteForcesBecomeZeroAndAreCounted) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  bool all_finite = true;
  const SessionStats stats = session.run(
      [&](const LoopState& s, double) {
        return follow(s, s.t_s > 0.05 && s.t_s < 0.06 ? Vector3d(nan, 0, 0) : Vector3d(1, 0, 0));
      },
      [&](std::int64_t k, double dt) {
        rig.master.step(dt);
        rig.slave.step(dt);
        all_finite = all_finite && session.last_master_force().allFinite();
        return k < 100;
      });
  EXPECT_TRUE(all_finite);
  EXPECT_GE(stats.nonfinite_commands, 9);
  EXPECT_LE(stats.nonfinite_commands, 11);
}

TEST(Session, AHugeFiniteForceBecomesZeroAndIsCountedWhileAStrongOneIsSaturated) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double during_huge = -1, during_strong = -1;
  const SessionStats stats = session.run(
      [&](const LoopState& s, double) {
        if (s.t_s > 1.05 && s.t_s < 1.06) return follow(s, Vector3d(1e6, 0, 0));  // a broken sensor
        if (s.t_s > 1.15 && s.t_s < 1.16) return follow(s, Vector3d(30, 0, 0));   // above 12 N
        return follow(s, Vector3d(1, 0, 0));
      },
      [&](std::int64_t k, double dt) {
        rig.master.step(dt);
        rig.slave.step(dt);
        if (k == 1056) during_huge = session.last_master_force().norm();
        if (k == 1156) during_strong = session.last_master_force().norm();
        return k < 1200;
      });
  EXPECT_EQ(during_huge, 0.0);
  EXPECT_NEAR(during_strong, rig.config.master_tank.max_force_N, 1e-9);
  EXPECT_GE(stats.implausible_commands, 9);
  EXPECT_LE(stats.implausible_commands, 11);
  EXPECT_EQ(stats.nonfinite_commands, 0);
}

TEST(Session, GuidanceFadesWhenPerceptionStopsWithoutAJump) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double last_publish_t = 0, largest_step = 0, previous = 0;
  double weight_at_half_second = -1;
  session.run([&](const LoopState& s, double) { return follow(s); },
              [&](std::int64_t k, double dt) {
                rig.master.step(dt);
                rig.slave.step(dt);
                const double t = static_cast<double>(k) * dt;
                if (t < 1.0 && k % 33 == 0) {
                  rig.publish_bolt_below_tool();
                  last_publish_t = t;
                }
                const double fz = session.last_state().F_vf_base_N.z();
                if (k > 100) largest_step = std::max(largest_step, std::abs(fz - previous));
                previous = fz;
                if (weight_at_half_second < 0 && t >= last_publish_t + 0.5 + 0.002 && t > 1.0) {
                  weight_at_half_second = session.last_state().guidance_weight;
                }
                return k < 2000;
              });
  EXPECT_EQ(weight_at_half_second, 0.0) << "gone within 0.5 s of the last snapshot";
  EXPECT_LT(largest_step, 0.05) << "no force jump [N per cycle]";
}

TEST(Session, GuidanceThatComesBackAfterAGapRampsIn) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double largest_step_after_gap = 0, previous = 0, weight_gone = -1, weight_full_at = -1;
  session.run([&](const LoopState& s, double) { return follow(s); },
              [&](std::int64_t k, double dt) {
                rig.master.step(dt);
                rig.slave.step(dt);
                const double t = static_cast<double>(k) * dt;
                // Perception for 1 s, silent for 0.8 s, then back.
                if ((t < 1.0 || t >= 1.8) && k % 33 == 0) rig.publish_bolt_below_tool();
                const LoopState& s = session.last_state();
                if (t > 1.7 && t < 1.8 && weight_gone < 0) weight_gone = s.guidance_weight;
                if (t >= 1.8 && weight_full_at < 0 && s.guidance_weight >= 1.0) weight_full_at = t;
                const double fz = s.F_vf_base_N.z();
                if (t >= 1.8) largest_step_after_gap = std::max(largest_step_after_gap, std::abs(fz - previous));
                previous = fz;
                return k < 3000;
              });
  EXPECT_EQ(weight_gone, 0.0);
  ASSERT_GT(weight_full_at, 0.0) << "guidance came back";
  EXPECT_NEAR(weight_full_at - 1.8, rig.config.fixture_ramp_in_s, 0.05) << "over the ramp, not in a step";
  EXPECT_LT(largest_step_after_gap, 0.05) << "no force jump when it comes back [N per cycle]";
}

// An active controller pushing the operator along its own motion: the master port delivers no
// more than the tank's initial energy, computed from the applied forces and master positions.
TEST(Session, AnActiveControllerIsHeldPassive) {
  Rig rig;
  Session session(rig.master, rig.slave, rig.fixtures, rig.config);
  double net = 0, wanted = 0;
  Vector3d last_p = Vector3d::Zero(), last_wanted = Vector3d::Zero();
  auto push_along = [](const Vector3d& v) {
    return v.norm() > 1e-6 ? Vector3d(10.0 * v.normalized()) : Vector3d::Zero();
  };
  const SessionStats stats =
      session.run([&](const LoopState& s, double) { return follow(s, push_along(s.master.v_master_handle_m_s)); },
                  [&](std::int64_t k, double dt) {
                    if (k % 1000 == 0) {  // strokes of 5 cm back and forth
                      const Vector3d from = rig.master.read().p_master_handle_m,
                                     to = (k / 1000) % 2 == 0 ? Vector3d(0.05, 0, 0) : Vector3d::Zero();
                      rig.master.reach({from, to, rig.master.time_s(), 0.8});
                    }
                    rig.master.step(dt);  // moves the handle under the force the session commanded last cycle
                    rig.slave.step(dt);
                    const Vector3d p = rig.master.read().p_master_handle_m;
                    net += rig.master.applied_force().dot(p - last_p);
                    wanted += last_wanted.dot(p - last_p);
                    last_p = p;
                    last_wanted = push_along(rig.master.read().v_master_handle_m_s);
                    return k < 8000;
                  });
  EXPECT_GT(wanted, 2.0) << "the controller asks for more energy than the tank holds";
  EXPECT_LE(net, rig.config.master_tank.initial_J - rig.config.master_tank.min_J + 2e-3);
  EXPECT_GE(stats.tank_min_J, rig.config.master_tank.min_J - 2e-3);
}

// A low master tank blends in a handle damper that takes energy from the operator's motion and
// does not keep it: with the same reach the tank ends where it would have ended without the
// damper, and the damper's take is what integral of blend B v^2 dt predicts.
TEST(Session, ALowTankBlendsInAHandleDamperThatDissipates) {
  double end_level[2] = {0, 0}, damped[2] = {0, 0};
  for (int with_damper = 0; with_damper < 2; ++with_damper) {
    Rig rig;
    rig.config.master_tank.initial_J = 0.3;  // below H_desired 1.5 J: the blend is 0.83
    rig.config.low_tank_damping_Ns_m = with_damper ? 20.0 : 0.0;
    Session session(rig.master, rig.slave, rig.fixtures, rig.config);
    const SessionStats stats =
        session.run([&](const LoopState& s, double) { return follow(s); },
                    [&](std::int64_t k, double dt) {
                      if (k == 10) rig.master.reach({Vector3d::Zero(), Vector3d(0.03, 0, 0), rig.master.time_s(), 0.5});
                      rig.master.step(dt);
                      rig.slave.step(dt);
                      if (with_damper && k > 100 && k < 400) {
                        const LoopState& st = session.last_state();
                        EXPECT_LE(session.last_master_force().dot(st.master.v_master_handle_m_s), 1e-12)
                            << "the damper only takes energy from the operator, at cycle " << k;
                      }
                      return k < 800;
                    });
    end_level[with_damper] = session.master_tank_J();
    damped[with_damper] = stats.damped_J;
  }
  // A 3 cm minimum-jerk reach in 0.5 s: integral of v^2 dt is about 0.0026 m^2/s, so 20 Ns/m at a
  // blend of 0.83 takes about 0.04 J.
  EXPECT_EQ(damped[0], 0.0);
  EXPECT_GT(damped[1], 0.02);
  EXPECT_LT(damped[1], 0.08);
  EXPECT_NEAR(end_level[1], end_level[0], 0.005) << "the tank keeps none of it";
}

}  // namespace
}  // namespace vfix::teleop
