#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vfix/constraints/profile.hpp"

namespace vfix::constraints {
namespace {

ExponentialProfile profile() { return ExponentialProfile{3.0, 0.02, 0.004, 0.08}; }

TEST(Profile, FollowsThePapersExponentialBetweenCoreAndTaper) {
  const auto p = profile();
  for (double d : {0.005, 0.01, 0.02, 0.035}) EXPECT_NEAR(p.magnitude(d), 3.0 * std::exp(-d / 0.02), 1e-12) << d;
}

TEST(Profile, IsContinuousAtCoreTaperAndRange) {
  const auto p = profile();
  const double eps = 1e-9;
  for (double d : {p.core_radius_m, p.taper_start_m(), p.range_m}) {
    EXPECT_NEAR(p.magnitude(d - eps), p.magnitude(d + eps), 1e-6) << "at " << d;
  }
  EXPECT_EQ(p.magnitude(p.range_m), 0.0);
  EXPECT_EQ(p.magnitude(1.0), 0.0);
}

TEST(Profile, CoreIsALinearSpringVanishingAtTheCentre) {
  const auto p = profile();
  EXPECT_EQ(p.magnitude(0.0), 0.0);
  const double k = p.core_stiffness_N_per_m();
  EXPECT_NEAR(k * p.core_radius_m, 3.0 * std::exp(-p.core_radius_m / 0.02), 1e-12);
  EXPECT_NEAR(p.magnitude(0.001), k * 0.001, 1e-12);
  EXPECT_NEAR(p.magnitude(0.003), k * 0.003, 1e-12);
}

TEST(Profile, WithoutCoreTheMagnitudeAtContactIsTheGain) {
  auto p = profile();
  p.core_radius_m = 0.0;
  EXPECT_NEAR(p.magnitude(0.0), 3.0, 1e-12);
  EXPECT_NEAR(p.magnitude(-0.01), 3.0, 1e-12) << "penetration is treated as contact";
}

TEST(Profile, EnergyIsTheIntegralOfTheMagnitude) {
  const auto p = profile();
  const double h = 1e-6;
  for (double d = 0.0005; d < p.range_m; d += 0.0013) {
    const double derivative = (p.energy(d + h) - p.energy(d - h)) / (2 * h);
    EXPECT_NEAR(-derivative, p.magnitude(d), 1e-5) << "d = " << d;
  }
  EXPECT_NEAR(p.energy(p.range_m), 0.0, 1e-15);
  EXPECT_GT(p.energy(0.0), p.energy(0.01));
}

TEST(Profile, ValidateNamesTheBadField) {
  auto expect_error = [](ExponentialProfile p, const char* field) {
    try {
      p.validate("test");
      FAIL() << "accepted a bad " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  auto p = profile();
  p.gain_N = -1.0;
  expect_error(p, "gain_N");
  p = profile();
  p.length_m = 0.0;
  expect_error(p, "length_m");
  p = profile();
  p.range_m = std::numeric_limits<double>::quiet_NaN();
  expect_error(p, "range_m");
  p = profile();
  p.core_radius_m = 0.05;
  expect_error(p, "core_radius_m");
  EXPECT_NO_THROW(profile().validate("test"));
}

}  // namespace
}  // namespace vfix::constraints
