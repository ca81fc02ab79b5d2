// The simulated experiment's configuration: its defaults are the session's, so that a trial run
// through `vfix teleop --sim` and a library user's Session behave alike.
#include <gtest/gtest.h>

#include "vfix/sim/experiment.hpp"
#include "vfix/teleop/session.hpp"

namespace vfix::sim {
namespace {

TEST(ExperimentConfig, TheLowTankDamperDefaultsToTheSessions) {
  EXPECT_EQ(ExperimentConfig{}.low_tank_damping_Ns_m, teleop::SessionConfig{}.low_tank_damping_Ns_m);
}

}  // namespace
}  // namespace vfix::sim
