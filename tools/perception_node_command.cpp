// vfix perception-node: the camera side as a ROS 1 node (stereo pair and tf in, parts out).
#include <cstdio>
#include <stdexcept>

#include "commands.hpp"
#if VFIX_HAVE_ROS
#include "vfix/ros/perception_node.hpp"
#endif

namespace vfix::tools {

std::function<int()> add_perception_node_command(CLI::App& app) {
  struct Options {
    std::string task = VFIX_SOURCE_DIR "/data/tasks/pick_and_place.yaml";
#if VFIX_HAVE_ROS
    ros_bridge::PerceptionNodeOptions node;
#endif
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "perception-node", "The camera side as a ROS 1 node: subscribes a stereo pair and tf, publishes the parts");
  cmd->footer(
      "Needs a ROS master (ROS_MASTER_URI). Subscribes the two images and their CameraInfo (paired by header\n"
      "stamp) and takes the left camera's pose in the base frame from tf at the images' stamp. Publishes, stamped\n"
      "with the images' capture time, in the base frame: /vfix/parts (vfix_msgs/PartSet), /vfix/markers\n"
      "(visualization_msgs/MarkerArray: ns = class, id = track id; DELETE for an ended track), /vfix/fields\n"
      "(MarkerArray: each fixture's reach and the force on a slice above the parts, free and holding), /vfix/cloud\n"
      "(sensor_msgs/PointCloud2, with --cloud) and /diagnostics. A pair that arrives while the pipeline is busy\n"
      "replaces the waiting one (dropped and counted), so the node never falls behind the camera. docs/ros.md.");
#if VFIX_HAVE_ROS
  ros_bridge::PerceptionNodeOptions& n = o->node;
  cmd->add_option("--task", o->task, "Task YAML file (its perception: section; its fixtures: for /vfix/fields)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  cmd->add_option("--left-image", n.topics.left_image, "Left sensor_msgs/Image topic")->capture_default_str();
  cmd->add_option("--right-image", n.topics.right_image, "Right image topic")->capture_default_str();
  cmd->add_option("--left-info", n.topics.left_info, "Left sensor_msgs/CameraInfo topic")->capture_default_str();
  cmd->add_option("--right-info", n.topics.right_info, "Right CameraInfo topic")->capture_default_str();
  cmd->add_option("--base-frame", n.topics.base_frame, "The tf frame the parts are expressed in")
      ->capture_default_str();
  cmd->add_flag("--rectified", n.rectified, "The images are rectified already (else the CameraInfo tells)");
  cmd->add_flag("--cloud", n.publish_cloud, "Also publish the height-cut cloud on /vfix/cloud");
  cmd->add_option("--tf-timeout", n.tf_timeout_s, "How long a pair may wait for its camera pose [s]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--duration", n.duration_s, "Stop after this many seconds (default: until Ctrl-C)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--name", n.node_name, "The node's name")->capture_default_str();
  return [o]() {
    o->node.detector = perception::load_detector_config(o->task);
    o->node.task = constraints::load_task_config(o->task);
    const ros_bridge::PerceptionNodeFigures f = ros_bridge::run_perception_node(o->node);
    std::printf(
        "perception-node: %llu pairs received, %llu processed, %llu dropped, %llu without a camera pose; median %.1f "
        "ms per pair\n",
        static_cast<unsigned long long>(f.pairs_received), static_cast<unsigned long long>(f.pairs_processed),
        static_cast<unsigned long long>(f.pairs_dropped), static_cast<unsigned long long>(f.pairs_without_pose),
        f.frame_ms_median);
    return 0;
  };
#else
  cmd->allow_extras();
  return []() -> int {
    throw std::runtime_error(
        "perception-node: this vfix was built without ROS (scripts/install-deps.sh installs ROS 1; CMake option "
        "VFIX_ROS)");
  };
#endif
}

}  // namespace vfix::tools
