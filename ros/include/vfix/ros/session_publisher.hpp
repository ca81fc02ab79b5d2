#pragma once
// The control side's state on ROS, for RViz and rosbag record: a thread of its own samples the
// loop's latest state (through a wait-free mailbox the loop writes; nothing here reaches the loop)
// and publishes, stamped when sampled:
//   /tf                    base frame -> tool_frame (the tool's pose)
//   /vfix/guidance_force   geometry_msgs/WrenchStamped, in tool_frame (RViz draws it at the tool)
//   /vfix/session          vfix_msgs/SessionState: phase, guidance weight, parts' age, force, tanks

#include <Eigen/Geometry>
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

class SessionPublisher {
 public:
  /// `sample` runs on the publisher's thread at rate_hz; false: nothing new, nothing published.
  /// Needs the process to be a ROS node already (init_ros_node).
  SessionPublisher(const std::string& base_frame, const std::string& tool_frame, double rate_hz,
                   std::function<bool(SessionSample*)> sample);
  ~SessionPublisher();
  SessionPublisher(const SessionPublisher&) = delete;
  SessionPublisher& operator=(const SessionPublisher&) = delete;
  std::uint64_t published() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::ros_bridge
