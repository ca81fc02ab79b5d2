#include "vfix/ros/camera_publisher.hpp"

#include <cv_bridge/cv_bridge.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/static_transform_broadcaster.h>

#include <atomic>
#include <stdexcept>

#include "conversions.hpp"

namespace vfix::ros_bridge {

struct StereoCameraPublisher::Impl {
  CameraPublisherOptions options;
  sensor_msgs::CameraInfo left_info, right_info;
  cv::Size left_size, right_size;
  ::ros::NodeHandle nh;
  ::ros::Publisher left, right, left_info_pub, right_info_pub, tf;
  tf2_ros::StaticTransformBroadcaster hand_eye;
  std::uint32_t seq = 0;
  std::atomic<std::uint64_t> published{0};
};

StereoCameraPublisher::StereoCameraPublisher(const perception::StereoCalibration& calibration,
                                             const CameraPublisherOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.options = options;
  s.left_info = to_camera_info_msg(calibration.left);
  s.right_info = to_camera_info_msg(calibration.right);
  s.left_size = calibration.left.image_size;
  s.right_size = calibration.right.image_size;
  const StereoTopics& t = options.topics;
  s.left = s.nh.advertise<sensor_msgs::Image>(t.left_image, 2);
  s.right = s.nh.advertise<sensor_msgs::Image>(t.right_image, 2);
  s.left_info_pub = s.nh.advertise<sensor_msgs::CameraInfo>(t.left_info, 2);
  s.right_info_pub = s.nh.advertise<sensor_msgs::CameraInfo>(t.right_info, 2);
  // A publisher of its own on /tf (not a TransformBroadcaster): it tells whether anyone listens.
  s.tf = s.nh.advertise<tf2_msgs::TFMessage>("/tf", 100);
  geometry_msgs::TransformStamped hand_eye;
  hand_eye.header.stamp = ::ros::Time(1.0);  // static: valid at every time
  hand_eye.header.frame_id = options.tool_frame;
  hand_eye.child_frame_id = options.camera_frame;
  hand_eye.transform = to_transform(options.T_tool_camera);
  s.hand_eye.sendTransform(hand_eye);
}

StereoCameraPublisher::~StereoCameraPublisher() = default;

void StereoCameraPublisher::publish(std::int64_t stamp_ns, const cv::Mat& left, const cv::Mat& right,
                                    const Eigen::Isometry3d& T_base_tool) {
  Impl& s = *impl_;
  if (left.type() != CV_8UC3 || right.type() != CV_8UC3 || left.size() != s.left_size || right.size() != s.right_size) {
    throw std::runtime_error("camera publisher: expected 8-bit BGR images of the calibration's size");
  }
  std_msgs::Header header;
  header.seq = s.seq++;
  header.stamp.fromNSec(static_cast<std::uint64_t>(stamp_ns));
  header.frame_id = s.options.camera_frame;
  tf2_msgs::TFMessage moving;
  geometry_msgs::TransformStamped base_tool;
  base_tool.header.stamp = header.stamp;
  base_tool.header.frame_id = s.options.topics.base_frame;
  base_tool.child_frame_id = s.options.tool_frame;
  base_tool.transform = to_transform(T_base_tool);
  moving.transforms.push_back(base_tool);
  s.tf.publish(moving);
  for (auto& [info, info_pub, image, image_pub] : {std::tuple{&s.left_info, &s.left_info_pub, &left, &s.left},
                                                   std::tuple{&s.right_info, &s.right_info_pub, &right, &s.right}}) {
    info->header = header;
    info_pub->publish(*info);
    image_pub->publish(cv_bridge::CvImage(header, "bgr8", *image).toImageMsg());
  }
  s.published.fetch_add(1);
}

bool StereoCameraPublisher::every_topic_subscribed() const {
  const Impl& s = *impl_;
  return s.left.getNumSubscribers() > 0 && s.right.getNumSubscribers() > 0 && s.left_info_pub.getNumSubscribers() > 0 &&
         s.right_info_pub.getNumSubscribers() > 0 && s.tf.getNumSubscribers() > 0;
}

std::uint64_t StereoCameraPublisher::pairs_published() const { return impl_->published.load(); }

}  // namespace vfix::ros_bridge
