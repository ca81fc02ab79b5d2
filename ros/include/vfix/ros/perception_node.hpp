#pragma once
// The camera side as a ROS 1 node: a stereo pair and tf in, the parts out. Pairs arrive on
// roscpp's callback thread and wait in a one-pair slot; the pipeline takes the newest whenever
// it is free, so a frame it cannot keep up with is dropped (and counted), never queued.
//
// Publishes, every processed pair, stamped with the images' capture time, in the base frame:
//   /vfix/parts    vfix_msgs/PartSet                    the confirmed parts (track id, class, position, pose, mesh)
//   /vfix/markers  visualization_msgs/MarkerArray       one ADD per part (ns = class, id = track id), a DELETE
//                                                       for each track that ended
//   /vfix/fields   visualization_msgs/MarkerArray       the fixtures' fields (part_publisher.hpp), with a task
//   /vfix/cloud    sensor_msgs/PointCloud2              the height-cut cloud (xyz, float32), when asked
//   /diagnostics   diagnostic_msgs/DiagnosticArray      frame time, pairs received, processed and dropped

#include <cstdint>
#include <optional>
#include <string>

#include "vfix/constraints/task_config.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/ros/stereo_bag.hpp"

namespace vfix::ros_bridge {

struct PerceptionNodeOptions {
  StereoTopics topics;
  bool rectified = false;  ///< As StereoBagOptions::rectified.
  perception::DetectorConfig detector;
  /// The task's fixtures, for /vfix/fields (none: no fields are drawn).
  std::optional<constraints::TaskConfig> task;
  bool publish_cloud = false;
  double tf_timeout_s = 0.1;  ///< How long a pair may wait for its camera pose in tf.
  double duration_s = 0;      ///< Stop after this long (0: until shut down, e.g. Ctrl-C).
  std::string node_name = "vfix_perception";
};

struct PerceptionNodeFigures {
  std::uint64_t pairs_received = 0, pairs_processed = 0, pairs_dropped = 0, pairs_without_pose = 0;
  double frame_ms_median = 0;  ///< The pipeline's time per processed pair.
};

/// Runs the node until ROS shuts down (SIGINT, rosnode kill) or duration_s has passed. Needs a
/// ROS master (ROS_MASTER_URI); throws std::runtime_error when none answers within 10 s. Prints a
/// progress line to stderr every 5 s.
PerceptionNodeFigures run_perception_node(const PerceptionNodeOptions& options);

}  // namespace vfix::ros_bridge
