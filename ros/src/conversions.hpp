#pragma once
// Between ROS 1 messages and vfix's types (inside the ros module only: ROS headers stay here).

#include <geometry_msgs/Transform.h>
#include <ros/time.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::ros_bridge {

/// "SECONDS.NANOSECONDS", the stamp exactly.
std::string stamp_text(const ::ros::Time& t);

Eigen::Isometry3d to_isometry(const geometry_msgs::Transform& t);
geometry_msgs::Transform to_transform(const Eigen::Isometry3d& T);

/// A CameraInfo as vfix's calibration of one camera; `rectified`: the images are rectified
/// already (P becomes the camera matrix, no distortion, identity R). Errors name `where`.
perception::CameraInfo to_camera_info(const sensor_msgs::CameraInfo& m, bool rectified, const std::string& where);
sensor_msgs::CameraInfo to_camera_info_msg(const perception::CameraInfo& c);

/// An image as 8-bit BGR (colour and Bayer encodings) or 8-bit grey (mono8, mono16); throws
/// std::runtime_error naming `where` for another encoding or a size other than `expected`.
cv::Mat decode_image(const sensor_msgs::Image& m, const std::string& where, const cv::Size& expected);

}  // namespace vfix::ros_bridge
