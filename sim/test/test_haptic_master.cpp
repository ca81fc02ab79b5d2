#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vfix/sim/haptic_master.hpp"

namespace vfix::sim {
namespace {

using Eigen::Vector3d;

TEST(MinimumJerkReach, StartsAndEndsAtRestAndPassesTheMidpointHalfway) {
  const MinimumJerkReach r{Vector3d(0, 0, 0), Vector3d(0.04, -0.02, 0.01), 1.0, 2.0};
  EXPECT_LT((r.position(0.5) - r.from).norm(), 1e-12);
  EXPECT_LT((r.position(3.5) - r.to).norm(), 1e-12);
  EXPECT_LT((r.position(2.0) - 0.5 * (r.from + r.to)).norm(), 1e-12);
  EXPECT_LT(r.velocity(1.0).norm(), 1e-12);
  EXPECT_LT(r.velocity(3.0).norm(), 1e-12);
  // The velocity is the derivative of the position.
  const double h = 1e-6;
  EXPECT_LT((r.velocity(1.7) - (r.position(1.7 + h) - r.position(1.7 - h)) / (2 * h)).norm(), 1e-6);
  // Peak speed of a minimum-jerk reach: 1.875 * distance / duration, at the middle.
  EXPECT_NEAR(r.velocity(2.0).norm(), 1.875 * (r.to - r.from).norm() / 2.0, 1e-12);
}

TEST(SimHapticMaster, TheHandleFollowsTheHand) {
  SimHapticMaster master(SimMasterConfig{});
  master.reach({Vector3d::Zero(), Vector3d(0.03, 0.01, -0.02), 0.0, 1.0});
  double worst_lag = 0;
  for (int k = 0; k < 1500; ++k) {
    master.step(0.001);
    worst_lag = std::max(
        worst_lag, (master.read().p_master_handle_m -
                    MinimumJerkReach{Vector3d::Zero(), Vector3d(0.03, 0.01, -0.02), 0.0, 1.0}.position(master.time_s()))
                       .norm());
  }
  EXPECT_LT((master.read().p_master_handle_m - Vector3d(0.03, 0.01, -0.02)).norm(), 0.001) << "settled on the target";
  EXPECT_LT(worst_lag, 0.006) << "a spring-damper grip lags a little";
  EXPECT_NEAR(master.read().stamp_s, 1.5, 1e-9) << "its state is stamped with its own clock";
}

TEST(SimHapticMaster, AForceDeflectsTheHandAsTheGripSpringSays) {
  SimMasterConfig config;
  config.hand_integral_N_per_m_s = 0;  // the grip spring alone
  SimHapticMaster master(config);
  master.command_force(Vector3d(3.0, 0, 0));
  for (int k = 0; k < 2000; ++k) master.step(0.001);
  // At rest: the hand's spring holds the device force, 3 N / 300 N/m = 1 cm.
  EXPECT_NEAR(master.read().p_master_handle_m.x(), 0.01, 0.0007);
}

TEST(SimHapticMaster, TheHandTakesUpASustainedLoadWithinSeconds) {
  SimHapticMaster master(SimMasterConfig{});
  master.command_force(Vector3d(8.0, 0, 0));
  double worst = 0;
  for (int k = 0; k < 6000; ++k) {
    master.step(0.001);
    worst = std::max(worst, master.read().p_master_handle_m.x());
  }
  EXPECT_LT(worst, 0.04);  // a step load: the grip spring's 2.7 cm and some overshoot
  EXPECT_LT(std::abs(master.read().p_master_handle_m.x()), 0.001);  // then back where the hand aims
}

// A hand that yields lets the handle go where the pull takes it and reports the effort it makes.
TEST(SimHapticMaster, AYieldingHandMovesItsAimAndReportsItsEffort) {
  SimHapticMaster master(SimMasterConfig{});
  master.command_force(Vector3d(0, 1.0, 0));
  for (int k = 0; k < 6000; ++k) master.step(0.001);
  EXPECT_LT(std::abs(master.read().p_master_handle_m.y()), 0.001) << "the hand took up the pull";
  EXPECT_NEAR(master.hand_force().y(), -1.0, 0.05) << "by pushing against it";
  master.set_yield(Vector3d(0, 0.004, 0));
  for (int k = 0; k < 4000; ++k) master.step(0.001);
  EXPECT_NEAR(master.read().p_master_handle_m.y(), 0.004, 0.0007) << "it went along by the yield";
  EXPECT_NEAR(master.aim().y(), 0.004, 1e-12);
  master.set_yield(Vector3d(NAN, 0, 0));
  EXPECT_TRUE(master.aim().allFinite()) << "a non-finite yield is refused";
}

TEST(SimHapticMaster, SaturatesRejectsNaNAndStaysInItsWorkspace) {
  SimMasterConfig c;
  c.tremor_amplitude_m = 0;
  c.noise_m = 0;
  SimHapticMaster master(c);
  master.command_force(Vector3d(0, 50, 0));
  EXPECT_NEAR(master.read().p_master_handle_m.norm(), 0.0, 1e-12);
  master.step(0.001);
  EXPECT_NEAR(master.applied_force().norm(), 12.0, 1e-12) << "Omega 7: 12 N";
  master.command_force(Vector3d(std::numeric_limits<double>::quiet_NaN(), 0, 0));
  master.step(0.001);
  EXPECT_EQ(master.applied_force().norm(), 0.0);
  // The hand reaches far beyond the device's range: the wall stops the handle near 7.5 cm.
  master.reach({Vector3d::Zero(), Vector3d(0.2, 0, 0), master.time_s(), 0.5});
  double farthest = 0;
  for (int k = 0; k < 2000; ++k) {
    master.step(0.001);
    farthest = std::max(farthest, master.read().p_master_handle_m.norm());
  }
  EXPECT_LT(farthest, 0.078);
  EXPECT_GT(farthest, 0.074);
}

TEST(SimHapticMaster, TremorIsSmallAndSeeded) {
  SimMasterConfig c;
  SimHapticMaster a(c), b(c);
  double spread = 0;
  for (int k = 0; k < 3000; ++k) {
    a.step(0.001);
    b.step(0.001);
    if (k > 1000) spread = std::max(spread, a.read().p_master_handle_m.norm());
  }
  EXPECT_EQ(a.read().p_master_handle_m, b.read().p_master_handle_m) << "same seed, same motion";
  EXPECT_GT(spread, 1e-5) << "the hand is never perfectly still";
  EXPECT_LT(spread, 0.002);
}

}  // namespace
}  // namespace vfix::sim
