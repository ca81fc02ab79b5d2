// vfix eval-stereo: a matcher's accuracy on a rectified pair with ground-truth disparity.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/perception/disparity.hpp"

namespace vfix::tools {

std::function<int()> add_eval_stereo_command(CLI::App& app) {
  struct Options {
    std::string left, right, ground_truth, algorithm = "sgbm3way";
    double gt_scale = 1.0;
    perception::DisparityConfig config;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("eval-stereo", "Score the stereo matcher on a rectified pair with ground truth");
  cmd->footer(
      "Prints bad1, bad2 (share [%] of pixels with ground truth and an estimate that are off by more than 1 / 2 px)\n"
      "and density (share [%] of ground-truth pixels with an estimate), each on its own line, then the time.");
  cmd->add_option("LEFT", o->left, "Rectified left image")->required()->check(CLI::ExistingFile);
  cmd->add_option("RIGHT", o->right, "Rectified right image")->required()->check(CLI::ExistingFile);
  cmd->add_option("GT", o->ground_truth, "Ground-truth disparity of the left image (8/16-bit, 0 = unknown)")
      ->required()
      ->check(CLI::ExistingFile);
  auto* gt_scale = cmd->add_option("--gt-scale", o->gt_scale,
                                   "Ground-truth value per pixel of disparity (16-bit ground truth: required)")
                       ->capture_default_str();
  cmd->add_option("--algorithm", o->algorithm, "bm, sgbm, sgbm3way or hh")->capture_default_str();
  cmd->add_option("--num-disparities", o->config.num_disparities, "Disparity search range [px]")->capture_default_str();
  cmd->add_option("--min-disparity", o->config.min_disparity, "Smallest disparity [px]")->capture_default_str();
  cmd->add_option("--block-size", o->config.block_size, "Matching block size [px]")->capture_default_str();
  cmd->add_option("--uniqueness", o->config.uniqueness_ratio, "Uniqueness ratio [%]")->capture_default_str();
  cmd->add_option("--speckle-window", o->config.speckle_window, "Speckle window [px], 0: off")->capture_default_str();
  cmd->add_option("--speckle-range", o->config.speckle_range, "Speckle range [px]")->capture_default_str();
  cmd->add_option("--lr-check", o->config.max_lr_difference, "Left-right check [px], < 0: off")->capture_default_str();
  cmd->add_flag("!--no-pad", o->config.pad_left_border, "Do not match the leftmost num-disparities columns");
  return [o, gt_scale]() {
    o->config.algorithm = perception::parse_stereo_algorithm(o->algorithm);
    const cv::Mat left = perception::read_image(o->left, cv::IMREAD_COLOR),
                  right = perception::read_image(o->right, cv::IMREAD_COLOR);
    const cv::Mat gt = perception::read_image(o->ground_truth, cv::IMREAD_UNCHANGED);
    if (left.empty()) throw std::runtime_error(o->left + ": cannot read the image");
    if (right.empty()) throw std::runtime_error(o->right + ": cannot read the image");
    if (gt.empty()) throw std::runtime_error(o->ground_truth + ": cannot read the image");
    if (left.size() != gt.size() || right.size() != left.size()) {
      throw std::runtime_error("eval-stereo: LEFT, RIGHT and GT must have one size");
    }
    if (!(std::isfinite(o->gt_scale) && o->gt_scale > 0))
      throw std::runtime_error("eval-stereo: --gt-scale must be > 0");
    if (gt.channels() != 1 || (gt.depth() != CV_8U && gt.depth() != CV_16U)) {
      throw std::runtime_error(o->ground_truth + ": ground truth must be one channel of 8 or 16 bits");
    }
    if (gt.depth() == CV_16U && gt_scale->count() == 0) {
      throw std::runtime_error(o->ground_truth +
                               ": 16-bit ground truth: give --gt-scale (its value per pixel of disparity: 256 for "
                               "KITTI, 64 for Middlebury 2014 PNGs, 1 for plain pixels)");
    }
    if (cv::countNonZero(gt) == 0) {
      throw std::runtime_error(o->ground_truth + ": no pixel has a ground-truth disparity (all are 0, unknown)");
    }
    o->config.validate();
    if (!o->config.can_match(left.size())) {
      throw std::runtime_error("eval-stereo: " + std::to_string(left.cols) + "x" + std::to_string(left.rows) +
                               " images are too small to match over min-disparity " +
                               std::to_string(o->config.min_disparity) + ", num-disparities " +
                               std::to_string(o->config.num_disparities) + ", block-size " +
                               std::to_string(o->config.block_size));
    }
    perception::DisparityMatcher matcher(o->config);
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat disparity = matcher.compute(left, right);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const perception::DisparityScores s = perception::score_disparity(disparity, gt, o->gt_scale);
    if (!(s.density_percent > 0)) {
      throw std::runtime_error("eval-stereo: the matcher found no disparity at any ground-truth pixel (no score)");
    }
    std::printf("bad1: %.2f\nbad2: %.2f\ndensity: %.2f\ntime_ms: %.0f\n", s.bad1_percent, s.bad2_percent,
                s.density_percent, ms);
    return 0;
  };
}

}  // namespace vfix::tools
