#pragma once
// Two V4L2 (or any OpenCV VideoCapture) devices as one stereo source.

#include <memory>
#include <string>

#include "vfix/devices/stereo_source.hpp"

namespace vfix::drivers {

/// Two OpenCV VideoCapture devices (V4L2 indices or paths), paired as they are read.
std::unique_ptr<devices::StereoSource> open_video_capture_stereo(const std::string& left, const std::string& right);

}  // namespace vfix::drivers
