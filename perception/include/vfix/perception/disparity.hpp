#pragma once
// Dense disparity on rectified pairs, and how it is scored against ground truth.

#include <opencv2/core.hpp>
#include <string>

namespace cv {
class StereoMatcher;  // opencv2/calib3d.hpp, kept out of this header
}

namespace vfix::perception {

enum class StereoAlgorithm { kBM, kSGBM, kSGBM3Way, kHH };
StereoAlgorithm parse_stereo_algorithm(const std::string& name);  ///< bm, sgbm, sgbm3way, hh
const char* to_string(StereoAlgorithm algorithm);

/// Defaults measured on Middlebury Aloe (opencv-doc), see docs/perception.md ("Stereo and calibration"): grey images, a
/// stricter uniqueness check, fine speckle filtering, and the left border padded so pixels
/// closer than numDisparities to it still get a disparity.
/// OpenCV stores disparities as 16-bit fixed point (1/16 px): beyond ~2047 px they overflow.
constexpr int kMaxDisparities = 1024;
/// The largest cost volume MODE_HH may allocate [bytes].
constexpr double kMaxCostVolumeBytes = 4e9;

struct DisparityConfig {
  StereoAlgorithm algorithm = StereoAlgorithm::kSGBM3Way;
  int min_disparity = 0;      ///< [px]
  int num_disparities = 224;  ///< [px], a positive multiple of 16, at most kMaxDisparities
  int block_size = 5;         ///< odd, 1..255; BM needs >= 5
  int uniqueness_ratio = 15;  ///< [%]
  int speckle_window = 200;   ///< [px]; 0 disables speckle filtering
  int speckle_range = 1;      ///< [px]
  int max_lr_difference = 1;  ///< left-right check [px]; < 0 disables it
  int pre_filter_cap = 63;
  bool pad_left_border =
      true;  ///< Match the leftmost columns too (from min_disparity on; left of it nothing can match).
  /// Throws std::invalid_argument naming the field.
  void validate() const;
  /// Whether an image of `size` leaves any column to match over this band (OpenCV 4.6 aborts on
  /// one that does not; DisparityMatcher returns no disparity for it instead).
  bool can_match(cv::Size size) const noexcept {
    const int padded = size.width + (pad_left_border ? num_disparities : 0);
    return padded > min_disparity + num_disparities + block_size && size.height >= block_size;
  }
};

/// Computes disparity maps; keeps OpenCV's matcher between calls (one per thread).
class DisparityMatcher {
 public:
  explicit DisparityMatcher(const DisparityConfig& config);
  /// Disparity of the left image [px], CV_32F, NaN where there is none. Inputs: rectified, same
  /// size, 8-bit grey or BGR (converted to grey).
  cv::Mat compute(const cv::Mat& left_rect, const cv::Mat& right_rect);
  const DisparityConfig& config() const { return config_; }

 private:
  DisparityConfig config_;
  cv::Ptr<cv::StereoMatcher> matcher_;
};

/// Middlebury-style scores: bad1/bad2 are the shares [%] of pixels with valid ground truth and an
/// estimate whose error exceeds 1/2 px; density is the share [%] of valid ground-truth pixels with
/// an estimate.
struct DisparityScores {
  double bad1_percent = 0, bad2_percent = 0, density_percent = 0;
  long ground_truth_pixels = 0, estimated_pixels = 0;
};

/// ground_truth: 8- or 16-bit, disparity = value / scale, 0 = unknown. Throws on size mismatch.
DisparityScores score_disparity(const cv::Mat& disparity, const cv::Mat& ground_truth, double scale);

}  // namespace vfix::perception
