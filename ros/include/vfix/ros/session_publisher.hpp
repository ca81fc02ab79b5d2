#pragma once
// The control side's state on ROS, for RViz and rosbag record: a thread of its own samples the
// loop's latest state (through a wait-free mailbox the loop writes; nothing here reaches the loop)
// and publishes, stamped when sampled:
//   /tf                    base frame -> tool_frame (the tool's pose)
//   /vfix/guidance_force   geometry_msgs/WrenchStamped, in tool_frame (RViz draws it at the tool)
//   /vfix/session          vfix_msgs/SessionState: phase, guidance weight, parts' age, force, tanks

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace vfix::ros_bridge {

struct SessionSample {
  Eigen::Isometry3d T_base_tool = Eigen::Isometry3d::Identity();
  Eigen::Vector3d F_guidance_base_N = Eigen::Vector3d::Zero();
  std::string phase;
  double guidance_weight = 0, parts_age_s = 0, master_tank_J = 0, slave_tank_J = 0;
};

struct SessionPublisherOptions {
  bool publish_tool_tf = true;  ///< false: the tool's pose is on /tf from elsewhere (the camera's publisher).
  /// The stamp of each sample [ns, ROS time]; empty: ROS's clock when sampled. A simulated session
  /// stamps with its own time.
  std::function<std::int64_t()> clock_ns;
};

/// The publisher's sample from a loop's: `LoopSample` has `record` (a teleop::LogRecord:
/// held_part -1 free, another negative value holding a part vision has no track for;
/// guidance_weight, fixtures_age_s, master_tank_J, slave_tank_J), `T_base_tool[16]` (column-major)
/// and `F_vf_base_N[3]`. A template, so this module needs nothing of teleop.
template <class LoopSample>
void fill_session_sample(const LoopSample& p, SessionSample* x) {
  x->T_base_tool.matrix() = Eigen::Map<const Eigen::Matrix4d>(p.T_base_tool);
  x->F_guidance_base_N = Eigen::Map<const Eigen::Vector3d>(p.F_vf_base_N);
  const int held = p.record.held_part;
  x->phase = held == -1 ? "free" : held < 0 ? "holding:unseen" : "holding:" + std::to_string(held);
  x->guidance_weight = p.record.guidance_weight;
  x->parts_age_s = p.record.fixtures_age_s;
  x->master_tank_J = p.record.master_tank_J;
  x->slave_tank_J = p.record.slave_tank_J;
}

class SessionPublisher {
 public:
  /// `sample` runs on the publisher's thread at rate_hz (wall clock); false: nothing new, nothing
  /// published. Needs the process to be a ROS node already (init_ros_node).
  SessionPublisher(const std::string& base_frame, const std::string& tool_frame, double rate_hz,
                   std::function<bool(SessionSample*)> sample, SessionPublisherOptions options = {});
  ~SessionPublisher();
  SessionPublisher(const SessionPublisher&) = delete;
  SessionPublisher& operator=(const SessionPublisher&) = delete;
  std::uint64_t published() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// /clock for a session that runs on its own time (lock-stepped simulation): a thread of its own
/// publishes `now_ns()` whenever it has advanced, at most every `period_s` of wall time. Nodes
/// that should follow it need /use_sim_time set before they start (set_use_sim_time).
class ClockPublisher {
 public:
  explicit ClockPublisher(std::function<std::int64_t()> now_ns, double period_s = 0.001);
  ~ClockPublisher();
  ClockPublisher(const ClockPublisher&) = delete;
  ClockPublisher& operator=(const ClockPublisher&) = delete;
  std::uint64_t published() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sets the master's /use_sim_time (read by each node when it starts) for this object's life,
/// and puts back what was there before (or removes it) when it goes.
class UseSimTime {
 public:
  explicit UseSimTime(bool on);
  ~UseSimTime();
  UseSimTime(const UseSimTime&) = delete;
  UseSimTime& operator=(const UseSimTime&) = delete;

 private:
  bool had_ = false, previous_ = false;
};

}  // namespace vfix::ros_bridge
