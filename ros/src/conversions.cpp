#include "conversions.hpp"

#include <cv_bridge/cv_bridge.h>
#include <sensor_msgs/image_encodings.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace vfix::ros_bridge {

std::string stamp_text(const ::ros::Time& t) {
  char text[32];
  std::snprintf(text, sizeof text, "%u.%09u", t.sec, t.nsec);
  return text;
}

Eigen::Isometry3d to_isometry(const geometry_msgs::Transform& t) {
  const Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t.translation.x, t.translation.y, t.translation.z);
  return T;
}

geometry_msgs::Transform to_transform(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  geometry_msgs::Transform t;
  t.translation.x = T.translation().x();
  t.translation.y = T.translation().y();
  t.translation.z = T.translation().z();
  t.rotation.w = q.w();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  return t;
}

perception::CameraInfo to_camera_info(const sensor_msgs::CameraInfo& m, bool rectified, const std::string& where) {
  perception::CameraInfo c;
  c.camera_name = where;
  c.image_size = cv::Size(static_cast<int>(m.width), static_cast<int>(m.height));
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      c.K(r, k) = m.K[static_cast<std::size_t>(3 * r + k)];
      c.R(r, k) = m.R[static_cast<std::size_t>(3 * r + k)];
    }
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) c.P(r, k) = m.P[static_cast<std::size_t>(4 * r + k)];
  c.distortion_model = m.distortion_model.empty() ? "plumb_bob" : m.distortion_model;
  c.D.assign(m.D.begin(), m.D.end());
  if (c.distortion_model != "plumb_bob" && c.distortion_model != "rational_polynomial") {
    throw std::runtime_error(where + ": distortion_model '" + c.distortion_model +
                             "': expected plumb_bob or rational_polynomial");
  }
  if (c.D.empty()) c.D.assign(c.distortion_model == "plumb_bob" ? 5 : 8, 0.0);
  if (rectified) {
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) c.K(r, k) = c.P(r, k);
    c.R = cv::Matx33d::eye();
    std::fill(c.D.begin(), c.D.end(), 0.0);
  }
  return c;
}

sensor_msgs::CameraInfo to_camera_info_msg(const perception::CameraInfo& c) {
  sensor_msgs::CameraInfo m;
  m.width = static_cast<std::uint32_t>(c.image_size.width);
  m.height = static_cast<std::uint32_t>(c.image_size.height);
  m.distortion_model = c.distortion_model;
  m.D.assign(c.D.begin(), c.D.end());
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      m.K[static_cast<std::size_t>(3 * r + k)] = c.K(r, k);
      m.R[static_cast<std::size_t>(3 * r + k)] = c.R(r, k);
    }
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 4; ++k) m.P[static_cast<std::size_t>(4 * r + k)] = c.P(r, k);
  return m;
}

namespace {
bool is_supported_encoding(const std::string& e) {
  namespace enc = sensor_msgs::image_encodings;
  return e == enc::MONO8 || e == enc::MONO16 || e == enc::BGR8 || e == enc::RGB8 || e == enc::BGRA8 ||
         e == enc::RGBA8 || e == enc::BAYER_RGGB8 || e == enc::BAYER_BGGR8 || e == enc::BAYER_GBRG8 ||
         e == enc::BAYER_GRBG8;
}

}  // namespace

cv::Mat decode_image(const sensor_msgs::Image& m, const std::string& where, const cv::Size& expected) {
  if (!is_supported_encoding(m.encoding)) {
    throw std::runtime_error(where + ": encoding '" + m.encoding +
                             "': expected mono8, mono16, bgr8, rgb8, bgra8, rgba8 or bayer_{rggb,bggr,gbrg,grbg}8");
  }
  if (static_cast<int>(m.width) != expected.width || static_cast<int>(m.height) != expected.height) {
    throw std::runtime_error(where + ": image is " + std::to_string(m.width) + "x" + std::to_string(m.height) +
                             ", its CameraInfo says " + std::to_string(expected.width) + "x" +
                             std::to_string(expected.height));
  }
  namespace enc = sensor_msgs::image_encodings;
  const bool grey = m.encoding == enc::MONO8 || m.encoding == enc::MONO16;
  try {
    return cv_bridge::toCvCopy(m, grey ? enc::MONO8 : enc::BGR8)->image;
  } catch (const cv_bridge::Exception& e) {
    throw std::runtime_error(where + ": cannot convert the image: " + e.what());
  }
}

}  // namespace vfix::ros_bridge
