#include "vfix/perception/stereo_rectifier.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace vfix::perception {

StereoRectifier::StereoRectifier(const StereoCalibration& c)
    : size_(c.left.image_size), passthrough_(c.already_rectified()) {
  if (passthrough_) return;
  cv::initUndistortRectifyMap(c.left.K, c.left.D, c.left.R, c.left.P, size_, CV_16SC2, map_left_[0], map_left_[1]);
  cv::initUndistortRectifyMap(c.right.K, c.right.D, c.right.R, c.right.P, size_, CV_16SC2, map_right_[0],
                              map_right_[1]);
}

void StereoRectifier::rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat* left_rect,
                              cv::Mat* right_rect) const {
  if (left_raw.size() != size_ || right_raw.size() != size_) {
    throw std::invalid_argument("StereoRectifier: images are " + std::to_string(left_raw.cols) + "x" +
                                std::to_string(left_raw.rows) + " and " + std::to_string(right_raw.cols) + "x" +
                                std::to_string(right_raw.rows) + ", the calibration is for " +
                                std::to_string(size_.width) + "x" + std::to_string(size_.height));
  }
  if (passthrough_) {
    *left_rect = left_raw;
    *right_rect = right_raw;
    return;
  }
  cv::remap(left_raw, *left_rect, map_left_[0], map_left_[1], cv::INTER_LINEAR);
  cv::remap(right_raw, *right_rect, map_right_[0], map_right_[1], cv::INTER_LINEAR);
}

}  // namespace vfix::perception
