#pragma once
// The simulated session on ROS (`vfix teleop --sim --ros`): what a user would see of a real cell
// with a camera driver and vfix's nodes. Everything here runs off the 1 kHz loop: the loop only
// writes a wait-free mailbox (sample()) and an atomic clock; a publisher thread of its own reads
// them, and the perception thread publishes what it rendered and found.
//
// Published: both images and their CameraInfo, /tf base -> tool (each frame) and tool -> camera
// (static); the parts, their markers and fields (/vfix/parts, /vfix/markers, /vfix/fields) and the
// height-cut cloud (/vfix/cloud) when the session's own perception finds them; the session's state
// (/vfix/guidance_force, /vfix/session) at 50 Hz; and, lock-stepped, /clock. With the parts taken
// from a topic instead (vfix perception-node in another process), each published frame's PartSet
// is waited for when lock-stepped. ROS-free header: built without ROS, the constructor throws.

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/task_config.hpp"
#include "vfix/core/snapshot_channel.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/stereo_calibration.hpp"
#include "vfix/sim/experiment.hpp"
#include "vfix/sim/perception_worker.hpp"
#include "vfix/teleop/log_record.hpp"

namespace vfix::sim {

/// The loop's state as the state publisher shows it (copied whole into a mailbox each cycle).
struct RosLoopSample {
  teleop::LogRecord record;
  double T_base_tool[16];
  double F_vf_base_N[3];
};
static_assert(teleop::LogRecord::kFree == -1, "ros_bridge::fill_session_sample reads -1 as free");

class RosTrial {
 public:
  /// Joins the ROS master (ROS_MASTER_URI; throws naming it when none answers within 10 s), sets
  /// /use_sim_time to `lockstep` (restored when this goes), and advertises the camera's and the
  /// session's topics.
  RosTrial(const RosConfig& config, const perception::StereoCalibration& calibration,
           const Eigen::Isometry3d& T_tool_camera, const perception::DetectorConfig& detector, bool lockstep);
  ~RosTrial();
  RosTrial(const RosTrial&) = delete;
  RosTrial& operator=(const RosTrial&) = delete;

  /// The perception thread's hooks: publish every rendered pair; with the session's own detector,
  /// also the parts, fields and cloud it found.
  PerceptionHooks hooks();
  /// Parts from the topic: every PartSet becomes a FixtureSet in `out` (and a row block of
  /// fixtures_csv), then `delivered(stamp_s)` with the frame's session time. Waits up to
  /// config.wait_s for the node to be connected both ways; throws saying what is missing.
  void take_parts_from_topic(const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& out,
                             const std::string& fixtures_csv, std::function<void(double)> delivered);
  /// Parts from the topic: publishes the pair of the frame at t_s again (lock-stepped, when its
  /// PartSet is late); false when that is not the last pair published. Blocking I/O: for a
  /// lock-stepped loop that waits anyway.
  bool resend(double t_s);
  /// Loop side, wait-free and allocation-free: the session's time and state at t_s.
  void sample(double t_s, const RosLoopSample& state) noexcept;
  /// Stops the threads and deliveries; figures() and last_error() after this.
  void stop();
  RosFigures figures() const;
  /// The last error of the topic's PartSets (refused, stale, not buildable), empty when none.
  std::string last_error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::sim
