#pragma once
// A stereo camera's side of ROS, as a camera driver would publish it: both images (bgr8) with
// their CameraInfo (in the left optical frame, the ROS stereo convention: the baseline in the
// right P's Tx), /tf base -> tool at every pair's stamp and a latched /tf_static tool -> camera
// (the hand-eye), so an eye-in-hand node finds the camera pose at the images' stamp. Used by the
// simulated session on ROS. No ROS header here.

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "vfix/perception/stereo_calibration.hpp"
#include "vfix/ros/stereo_bag.hpp"

namespace vfix::ros_bridge {

struct CameraPublisherOptions {
  StereoTopics topics;  ///< Image and CameraInfo topics; base_frame is the parent of tool_frame.
  std::string tool_frame = "tool0";
  std::string camera_frame = "left_camera_optical_frame";
  Eigen::Isometry3d T_tool_camera = Eigen::Isometry3d::Identity();
};

class StereoCameraPublisher {
 public:
  /// Needs the process to be a ROS node already (init_ros_node).
  StereoCameraPublisher(const perception::StereoCalibration& calibration, const CameraPublisherOptions& options);
  ~StereoCameraPublisher();
  StereoCameraPublisher(const StereoCameraPublisher&) = delete;
  StereoCameraPublisher& operator=(const StereoCameraPublisher&) = delete;

  /// One pair (8-bit BGR, the calibration's size) captured at `stamp_ns` (ROS time [ns]) with the
  /// tool at T_base_tool: tf first, then the CameraInfo and images, all with that stamp.
  void publish(std::int64_t stamp_ns, const cv::Mat& left, const cv::Mat& right, const Eigen::Isometry3d& T_base_tool);
  /// True when every image and CameraInfo topic and /tf have a subscriber connected.
  bool every_topic_subscribed() const;
  std::uint64_t pairs_published() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::ros_bridge
