#pragma once
// The control side's end of /vfix/parts: a thread of its own (roscpp's callbacks on a queue of
// this object's) receives each vfix_msgs/PartSet and hands it on as a constraints::PartSet. The
// 1 kHz loop never sees ROS: what it reads is the FixtureSet the callback publishes.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vfix/constraints/part.hpp"
#include "vfix/core/log_histogram.hpp"

namespace vfix::ros_bridge {

struct PartSetSubscriberFigures {
  std::uint64_t received = 0;
  std::uint64_t refused = 0;  ///< In another frame than the expected base frame, or not finite.
  std::uint64_t stale = 0;    ///< Older than max_age_s on arrival (held up on the way, e.g. behind a cut link).
  core::LogHistogram ages_s;  ///< The age of each PartSet used: receipt (ROS clock) - capture stamp [s].
};

class PartSetSubscriber {
 public:
  /// on_parts runs on the subscriber's thread, one PartSet at a time; a PartSet older than
  /// max_age_s on arrival is not handed on (counted as stale). A part with a mesh_resource
  /// (file://PATH) gets that mesh, loaded once per resource. Needs a ROS master (ROS_MASTER_URI):
  /// throws std::runtime_error when none answers within `master_wait_s`.
  /// `clock_s` (optional) is the time ages are measured on [s, ROS time]: by default ROS's clock
  /// on arrival; a simulated session gives its own.
  PartSetSubscriber(const std::string& topic, const std::string& base_frame, double max_age_s,
                    std::function<void(const constraints::PartSet&)> on_parts, double master_wait_s = 10.0,
                    std::function<double()> clock_s = {});
  /// True once a publisher of the topic is connected.
  bool connected() const;
  ~PartSetSubscriber();
  PartSetSubscriber(const PartSetSubscriber&) = delete;
  PartSetSubscriber& operator=(const PartSetSubscriber&) = delete;

  PartSetSubscriberFigures figures() const;
  /// The last error on_parts threw (empty when none); the subscriber goes on with the next PartSet.
  std::string last_error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Makes this process a ROS node named `name` once (no SIGINT handler of ROS's: the caller's
/// Ctrl-C handling stays) and waits up to wait_s for the master; throws naming ROS_MASTER_URI.
void init_ros_node(const std::string& name, double wait_s);

}  // namespace vfix::ros_bridge
