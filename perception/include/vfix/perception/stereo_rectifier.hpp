#pragma once

#include <opencv2/core.hpp>

#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::perception {

/// Rectifies raw stereo pairs with maps computed once per calibration; passes images through
/// untouched when the calibration says they are already rectified.
class StereoRectifier {
 public:
  explicit StereoRectifier(const StereoCalibration& calibration);

  /// Precondition: both images have the calibration's size (std::invalid_argument otherwise).
  void rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat* left_rect, cv::Mat* right_rect) const;
  bool passthrough() const { return passthrough_; }

 private:
  cv::Size size_;
  bool passthrough_;
  cv::Mat map_left_[2], map_right_[2];
};

}  // namespace vfix::perception
