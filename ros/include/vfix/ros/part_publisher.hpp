#pragma once
// What the camera side says about the scene, on ROS, stamped with the images' capture time and in
// the base frame: the parts, their markers, and the fields of the fixtures made of them.
//   /vfix/parts    vfix_msgs/PartSet                 track id, class, position, optional pose, mesh resource
//   /vfix/markers  visualization_msgs/MarkerArray    one ADD per part (ns = class, id = track id), a DELETE
//                                                    for each track that ended
//   /vfix/fields   visualization_msgs/MarkerArray    the fixtures' guidance, per task phase (see below)
// Used by `vfix perception-node` and by the simulated session on ROS. No ROS header here.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/part.hpp"
#include "vfix/perception/detector_config.hpp"

namespace vfix::ros_bridge {

/// /vfix/fields, in two namespaces per phase ("free/..." with the gripper open, "holding/..." once
/// a part is held, every part then taking its holding role), so RViz can show either:
///   PHASE/reach  a translucent sphere per fixture with a role, as far as its point term reaches
///                (the profile's range): green attracts, red repels
///   PHASE/force  the guidance force on a tool in a horizontal slice `slice_above_parts_m` above the
///                highest part, one line per grid point (every `grid_step_m` over the parts'
///                extent plus `margin_m`), `length_per_N_m` long per newton, yellow to red as it
///                grows to the fixtures' saturation; points where it is below 2 % of that are left out
struct FieldDrawing {
  double grid_step_m = 0.015;
  double margin_m = 0.06;
  double slice_above_parts_m = 0.005;
  double length_per_N_m = 0.012;
};

class PartPublisher {
 public:
  /// Needs the process to be a ROS node already (init_ros_node). `detector` names the classes
  /// (colours) and their CAD models (mesh resources, file://ABSOLUTE_PATH).
  PartPublisher(const std::string& base_frame, const perception::DetectorConfig& detector, FieldDrawing fields = {});
  ~PartPublisher();
  PartPublisher(const PartPublisher&) = delete;
  PartPublisher& operator=(const PartPublisher&) = delete;

  /// Publishes `parts` stamped `stamp_ns` (ROS time [ns], exact: the images' header stamp) on
  /// /vfix/parts and /vfix/markers, and, when `fixtures` is given, their fields on /vfix/fields.
  /// One thread at a time.
  void publish(std::int64_t stamp_ns, const constraints::PartSet& parts, const constraints::FixtureSet* fixtures);
  /// The height-cut cloud on /vfix/cloud (sensor_msgs/PointCloud2: x, y, z float32, base frame),
  /// advertised on the first call; serialised only while someone subscribes.
  void publish_cloud(std::int64_t stamp_ns, const std::vector<Eigen::Vector3f>& points_base);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::ros_bridge
