#include "vfix/perception/disparity.hpp"

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace vfix::perception {

StereoAlgorithm parse_stereo_algorithm(const std::string& name) {
  if (name == "bm") return StereoAlgorithm::kBM;
  if (name == "sgbm") return StereoAlgorithm::kSGBM;
  if (name == "sgbm3way") return StereoAlgorithm::kSGBM3Way;
  if (name == "hh") return StereoAlgorithm::kHH;
  throw std::invalid_argument("stereo algorithm '" + name + "': expected bm, sgbm, sgbm3way or hh");
}

const char* to_string(StereoAlgorithm a) {
  switch (a) {
    case StereoAlgorithm::kBM: return "bm";
    case StereoAlgorithm::kSGBM: return "sgbm";
    case StereoAlgorithm::kSGBM3Way: return "sgbm3way";
    case StereoAlgorithm::kHH: return "hh";
  }
  return "?";
}

void DisparityConfig::validate() const {
  auto fail = [](const std::string& m) { throw std::invalid_argument("disparity: " + m); };
  if (num_disparities <= 0 || num_disparities % 16 != 0 || num_disparities > kMaxDisparities) {
    fail("num_disparities " + std::to_string(num_disparities) + " must be a positive multiple of 16, at most " +
         std::to_string(kMaxDisparities) + " (OpenCV's 16-bit fixed-point disparity)");
  }
  if (block_size < 1 || block_size % 2 == 0 || block_size > 255) {
    fail("block_size " + std::to_string(block_size) + " must be odd, 1..255");
  }
  if (min_disparity > kMaxDisparities) fail("min_disparity must be at most " + std::to_string(kMaxDisparities));
  if (algorithm == StereoAlgorithm::kBM && (block_size < 5 || block_size > 255))
    fail("block_size must be 5..255 for bm");
  if (min_disparity < 0) fail("min_disparity must be >= 0");
  if (uniqueness_ratio < 0 || speckle_window < 0 || speckle_range < 0)
    fail("uniqueness and speckle values must be >= 0");
  if (pre_filter_cap < 1 || pre_filter_cap > 63) fail("pre_filter_cap must be 1..63");
}

DisparityMatcher::DisparityMatcher(const DisparityConfig& config) : config_(config) {
  config_.validate();
  const DisparityConfig& c = config_;
  if (c.algorithm == StereoAlgorithm::kBM) {
    auto bm = cv::StereoBM::create(c.num_disparities, c.block_size);
    bm->setMinDisparity(c.min_disparity);
    bm->setUniquenessRatio(c.uniqueness_ratio);
    bm->setSpeckleWindowSize(c.speckle_window);
    bm->setSpeckleRange(c.speckle_range * 16);  // BM compares speckles in 1/16 px
    bm->setDisp12MaxDiff(c.max_lr_difference);
    bm->setPreFilterCap(std::min(c.pre_filter_cap, 63));
    matcher_ = bm;
    return;
  }
  const int mode = c.algorithm == StereoAlgorithm::kSGBM       ? cv::StereoSGBM::MODE_SGBM
                   : c.algorithm == StereoAlgorithm::kSGBM3Way ? cv::StereoSGBM::MODE_SGBM_3WAY
                                                               : cv::StereoSGBM::MODE_HH;
  const int area = c.block_size * c.block_size;  // grey input: one channel
  matcher_ =
      cv::StereoSGBM::create(c.min_disparity, c.num_disparities, c.block_size, 8 * area, 32 * area, c.max_lr_difference,
                             c.pre_filter_cap, c.uniqueness_ratio, c.speckle_window, c.speckle_range, mode);
}

cv::Mat DisparityMatcher::compute(const cv::Mat& left_rect, const cv::Mat& right_rect) {
  if (left_rect.empty() || left_rect.size() != right_rect.size()) {
    throw std::invalid_argument("DisparityMatcher: the two images must be non-empty and of one size");
  }
  cv::Mat left = left_rect, right = right_rect;
  if (left.channels() == 3) cv::cvtColor(left_rect, left, cv::COLOR_BGR2GRAY);
  if (right.channels() == 3) cv::cvtColor(right_rect, right, cv::COLOR_BGR2GRAY);
  if (left.depth() != CV_8U || right.depth() != CV_8U || left.channels() != 1 || right.channels() != 1) {
    throw std::invalid_argument("DisparityMatcher: expected 8-bit grey or BGR images");
  }
  // OpenCV leaves the first min_disparity + num_disparities columns without a value: padding the
  // left border by num_disparities gives them one where a match can lie inside the right image
  // (a column left of min_disparity has none: every match of it would lie left of the image).
  const int pad = config_.pad_left_border ? config_.num_disparities : 0;
  if (pad > 0) {
    cv::copyMakeBorder(left, left, 0, 0, pad, 0, cv::BORDER_REPLICATE);
    cv::copyMakeBorder(right, right, 0, 0, pad, 0, cv::BORDER_REPLICATE);
  }
  // MODE_HH keeps a cost volume of the whole image: refuse what would not fit in memory.
  const double hh_bytes = config_.algorithm == StereoAlgorithm::kHH
                              ? 2.0 * left.cols * left.rows * static_cast<double>(config_.num_disparities)
                              : 0.0;
  if (hh_bytes > kMaxCostVolumeBytes) {
    throw std::invalid_argument("disparity: hh over " + std::to_string(config_.num_disparities) + " disparities on " +
                                std::to_string(left.cols) + "x" + std::to_string(left.rows) + " needs " +
                                std::to_string(static_cast<long long>(hh_bytes / 1e9)) +
                                " GB; at most 4 GB (fewer disparities, or sgbm3way)");
  }
  // OpenCV 4.6's SGBM asserts in its buffer cleanup (and aborts the program from a destructor)
  // when no column is left to match: such an image has no disparity at all.
  if (!config_.can_match(left_rect.size())) {
    return cv::Mat(left_rect.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  }
  cv::Mat fixed16;
  matcher_->compute(left, right, fixed16);
  if (pad > 0) fixed16 = fixed16.colRange(pad, fixed16.cols);
  const short invalid_below = static_cast<short>(config_.min_disparity * 16);
  cv::Mat out(fixed16.size(), CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int y = 0; y < fixed16.rows; ++y) {
    const short* in = fixed16.ptr<short>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < fixed16.cols; ++x) o[x] = in[x] < invalid_below ? nan : in[x] / 16.0f;
  }
  return out;
}

DisparityScores score_disparity(const cv::Mat& disparity, const cv::Mat& ground_truth, double scale) {
  if (disparity.size() != ground_truth.size() || disparity.type() != CV_32F) {
    throw std::invalid_argument("score_disparity: disparity must be CV_32F of the ground truth's size");
  }
  if (ground_truth.channels() != 1 || (ground_truth.depth() != CV_8U && ground_truth.depth() != CV_16U)) {
    throw std::invalid_argument("score_disparity: ground truth must be 8- or 16-bit, one channel");
  }
  if (!(scale > 0)) throw std::invalid_argument("score_disparity: scale must be > 0");
  cv::Mat gt;
  ground_truth.convertTo(gt, CV_32F, 1.0 / scale);
  DisparityScores s;
  long bad1 = 0, bad2 = 0;
  for (int y = 0; y < gt.rows; ++y) {
    const float* g = gt.ptr<float>(y);
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < gt.cols; ++x) {
      if (g[x] <= 0.0f) continue;  // unknown
      ++s.ground_truth_pixels;
      if (!std::isfinite(d[x])) continue;
      ++s.estimated_pixels;
      const float e = std::abs(d[x] - g[x]);
      bad1 += e > 1.0f;
      bad2 += e > 2.0f;
    }
  }
  if (s.estimated_pixels > 0) {
    s.bad1_percent = 100.0 * static_cast<double>(bad1) / static_cast<double>(s.estimated_pixels);
    s.bad2_percent = 100.0 * static_cast<double>(bad2) / static_cast<double>(s.estimated_pixels);
  }
  if (s.ground_truth_pixels > 0) {
    s.density_percent = 100.0 * static_cast<double>(s.estimated_pixels) / static_cast<double>(s.ground_truth_pixels);
  }
  return s;
}

}  // namespace vfix::perception
