#pragma once
// The task phase as the paper switches it, and the blend that keeps the force continuous.

#include <Eigen/Core>
#include <array>

#include "vfix/constraints/fixture_set.hpp"

namespace vfix::constraints {

/// Runs in the control loop, once per cycle: allocation-free and lock-free.
///  - FREE -> HOLDING(id): the gripper closes (open -> closed edge) with the tool within
///    capture_radius of a graspable part; the nearest one is held.
///  - FREE -> HOLDING(unseen): the gripper reports an object (its rising edge) with no graspable
///    part near: vision lost the part or never confirmed it, but something is carried, so every
///    part takes its holding role all the same. A gripper that closes on nothing holds nothing.
///  - HOLDING -> FREE: the gripper opens.
/// A switch does not make the force jump: the force is a weighted sum of the fields of the recent
/// phases, the newest weight ramping linearly to 1 over blend_time (toggling mid-blend is smooth too).
class TaskPhaseTracker {
 public:
  /// Preconditions: capture_radius_m >= 0, blend_time_s >= 0 (0: switch at once).
  /// attract_held_end: at a grasp, the goal's pull moves to the held part's lower end (the tool's
  /// height above the FixtureSet's table, below the tool), when the table is known.
  TaskPhaseTracker(double capture_radius_m, double blend_time_s, bool attract_held_end = false) noexcept;

  /// Advances by dt_s [s] with the gripper state (closed; an object reported between the
  /// fingers) and the tool centre [m] (base frame).
  void update(double dt_s, bool gripper_closed, bool gripper_holds_object, const Eigen::Vector3d& p_tool_base,
              const FixtureSet& fixtures) noexcept;

  /// The phase in force now (the blend's target).
  const TaskState& state() const noexcept { return slots_[0].state; }
  /// True while an earlier phase still contributes.
  bool blending() const noexcept { return count_ > 1; }

  /// The blended, saturated guidance force [N] at p_tool_base.
  Eigen::Vector3d force(const Eigen::Vector3d& p_tool_base, const FixtureSet& fixtures) const noexcept;

 private:
  struct Slot {
    TaskState state;
    double weight;
  };
  void switch_to(const TaskState& next) noexcept;

  double capture_radius_m_;
  double blend_time_s_;
  bool attract_held_end_;
  bool gripper_was_closed_ = false, object_was_held_ = false;
  std::array<Slot, 4> slots_{};  // slots_[0] is the target; weights sum to 1
  int count_ = 1;
};

}  // namespace vfix::constraints
