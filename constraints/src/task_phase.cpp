#include "vfix/constraints/task_phase.hpp"

#include <algorithm>
#include <cmath>

namespace vfix::constraints {

TaskPhaseTracker::TaskPhaseTracker(double capture_radius_m, double blend_time_s, bool attract_held_end) noexcept
    : capture_radius_m_(capture_radius_m), blend_time_s_(blend_time_s), attract_held_end_(attract_held_end) {
  slots_[0] = {TaskState::free(), 1.0};
}

void TaskPhaseTracker::switch_to(const TaskState& next) noexcept {
  int found = -1;
  for (int i = 0; i < count_; ++i) {
    if (slots_[i].state == next) found = i;
  }
  if (found >= 0) {  // back to a phase that is still fading out: it keeps its weight
    std::rotate(slots_.begin(), slots_.begin() + found, slots_.begin() + found + 1);
  } else {
    if (count_ == static_cast<int>(slots_.size())) {
      // Three switches within one blend time: fold the oldest phase into the one before it.
      slots_[count_ - 2].weight += slots_[count_ - 1].weight;
      --count_;
    }
    std::rotate(slots_.begin(), slots_.begin() + count_, slots_.begin() + count_ + 1);
    slots_[0] = {next, 0.0};
    ++count_;
  }
  if (blend_time_s_ <= 0.0) {
    slots_[0].weight = 1.0;
    count_ = 1;
  }
}

void TaskPhaseTracker::update(double dt_s, bool gripper_closed, bool gripper_holds_object,
                              const Eigen::Vector3d& p_tool_base, const FixtureSet& fixtures) noexcept {
  const bool closing = gripper_closed && !gripper_was_closed_;
  const bool object_arrived = gripper_closed && gripper_holds_object && !object_was_held_;
  if ((closing || object_arrived) && state().phase == TaskState::Phase::kFree) {
    const int id = fixtures.graspable_part_near(p_tool_base, capture_radius_m_);
    TaskState next = id >= 0 ? TaskState::holding(id) : TaskState::holding_unseen();
    const Eigen::Vector4d& table = fixtures.table_plane_base();
    const double n = table.head<3>().norm();
    if (attract_held_end_ && n > 1e-9 && p_tool_base.allFinite()) {
      // The part stood on the table: its lower end is as far below the tool as the table is.
      const double height = (table.head<3>().dot(p_tool_base) + table.w()) / n;
      if (height > 0) next.held_end_from_tool_base = -height * table.head<3>() / n;
    }
    if (id >= 0 || gripper_holds_object) switch_to(next);
  } else if (!gripper_closed && gripper_was_closed_ && state().phase == TaskState::Phase::kHolding) {
    switch_to(TaskState::free());
  }
  gripper_was_closed_ = gripper_closed;
  object_was_held_ = gripper_closed && gripper_holds_object;

  if (count_ == 1) return;
  const double dt = std::isfinite(dt_s) && dt_s > 0.0 ? dt_s : 0.0;
  const double w0 = slots_[0].weight;
  const double w1 = std::min(1.0, w0 + dt / blend_time_s_);
  if (w1 >= 1.0 - 1e-9) {
    slots_[0].weight = 1.0;
    count_ = 1;
    return;
  }
  const double scale = (1.0 - w1) / (1.0 - w0);
  for (int i = 1; i < count_; ++i) slots_[i].weight *= scale;
  slots_[0].weight = w1;
}

Eigen::Vector3d TaskPhaseTracker::force(const Eigen::Vector3d& p_tool_base, const FixtureSet& fixtures) const noexcept {
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (int i = 0; i < count_; ++i) total += slots_[i].weight * fixtures.force(p_tool_base, slots_[i].state);
  return total;
}

}  // namespace vfix::constraints
