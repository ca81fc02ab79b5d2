#pragma once
// A simulated Omega 7 held by a simulated operator: the handle is a point mass inside the
// device's workspace sphere, pulled by the operator's hand through a spring-damper; the hand
// follows minimum-jerk reaches with physiological tremor and noise.

#include <random>
#include <vector>

#include "vfix/devices/haptic_device.hpp"

namespace vfix::sim {

/// A minimum-jerk reach from `from` to `to` starting at t0 and lasting duration_s:
/// p(t) = from + (to - from) (10 s^3 - 15 s^4 + 6 s^5), s = (t - t0) / duration, clamped.
struct MinimumJerkReach {
  Eigen::Vector3d from = Eigen::Vector3d::Zero(), to = Eigen::Vector3d::Zero();
  double t0_s = 0, duration_s = 1;
  Eigen::Vector3d position(double t_s) const noexcept;
  Eigen::Vector3d velocity(double t_s) const noexcept;
};

struct SimMasterConfig {
  double handle_mass_kg = 0.22;       ///< Omega 7's apparent translational mass, about
  double hand_stiffness_N_m = 300.0;  ///< The grip: hand to handle.
  double hand_damping_Ns_m = 6.0;
  /// The hand takes up a sustained load (a weight fed back) as a person does, over about
  /// stiffness / integral = 1 s: grip force += integral * integral of (aim - handle) dt.
  double hand_integral_N_per_m_s = 300.0;
  double max_force_N = 12.0;          ///< Omega 7 continuous force.
  double workspace_radius_m = 0.075;  ///< A stiff wall beyond it (the device's mechanical limits).
  double wall_stiffness_N_m = 20000.0;
  double tremor_amplitude_m = 0.0002;  ///< 8-12 Hz physiological tremor of the hand.
  double tremor_hz = 9.0;
  double noise_m = 0.00005;  ///< White noise on the hand's aim.
  unsigned seed = 1;
};

class SimHapticMaster final : public devices::HapticDevice {
 public:
  explicit SimHapticMaster(const SimMasterConfig& config);

  devices::HapticState read() noexcept override;
  void command_force(const Eigen::Vector3d& F_N) noexcept override;

  /// The hand's next reach (it keeps its aim after the reach ends) and its gripper command.
  void reach(const MinimumJerkReach& reach) noexcept { reach_ = reach; }
  void set_gripper(double closure) noexcept { gripper_ = closure < 0 ? 0 : closure > 1 ? 1 : closure; }
  /// An offset [m] the hand adds to its aim: where it lets a felt pull take it (the operator's
  /// choice; zero by default).
  void set_yield(const Eigen::Vector3d& offset_m) noexcept {
    yield_ = offset_m.allFinite() ? offset_m : Eigen::Vector3d::Zero();
  }
  /// Advances the handle by dt_s [s] (semi-implicit Euler) under the hand, the commanded force and
  /// the workspace wall.
  void step(double dt_s) noexcept;

  double time_s() const noexcept { return t_; }
  /// The force the device applied in the last step after saturation [N].
  const Eigen::Vector3d& applied_force() const noexcept { return applied_; }
  /// The force the hand exerted on the handle in the last step [N] (what the operator feels
  /// as their own effort).
  const Eigen::Vector3d& hand_force() const noexcept { return hand_; }
  /// Where the hand aims now, without tremor and noise [m].
  Eigen::Vector3d aim() const noexcept { return reach_.position(t_) + yield_; }

 private:
  SimMasterConfig config_;
  std::mt19937 rng_;
  std::normal_distribution<double> noise_;
  MinimumJerkReach reach_;
  double t_ = 0, gripper_ = 0;
  Eigen::Vector3d p_ = Eigen::Vector3d::Zero(), v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d hand_integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d commanded_ = Eigen::Vector3d::Zero(), applied_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d yield_ = Eigen::Vector3d::Zero(), hand_ = Eigen::Vector3d::Zero();
};

}  // namespace vfix::sim
