// vfix eval-stereo: a matcher's accuracy on a rectified pair with ground-truth disparity.
#include <chrono>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "commands.hpp"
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
  cmd->add_option("--gt-scale", o->gt_scale, "Ground-truth value per pixel of disparity")->capture_default_str();
  cmd->add_option("--algorithm", o->algorithm, "bm, sgbm, sgbm3way or hh")->capture_default_str();
  cmd->add_option("--num-disparities", o->config.num_disparities, "Disparity search range [px]")->capture_default_str();
  cmd->add_option("--min-disparity", o->config.min_disparity, "Smallest disparity [px]")->capture_default_str();
  cmd->add_option("--block-size", o->config.block_size, "Matching block size [px]")->capture_default_str();
  cmd->add_option("--uniqueness", o->config.uniqueness_ratio, "Uniqueness ratio [%]")->capture_default_str();
  cmd->add_option("--speckle-window", o->config.speckle_window, "Speckle window [px], 0: off")->capture_default_str();
  cmd->add_option("--speckle-range", o->config.speckle_range, "Speckle range [px]")->capture_default_str();
  cmd->add_option("--lr-check", o->config.max_lr_difference, "Left-right check [px], < 0: off")->capture_default_str();
  cmd->add_flag("!--no-pad", o->config.pad_left_border, "Do not match the leftmost num-disparities columns");
  return [o]() {
    o->config.algorithm = perception::parse_stereo_algorithm(o->algorithm);
    const cv::Mat left = cv::imread(o->left), right = cv::imread(o->right);
    const cv::Mat gt = cv::imread(o->ground_truth, cv::IMREAD_UNCHANGED);
    if (left.empty()) throw std::runtime_error(o->left + ": cannot read the image");
    if (right.empty()) throw std::runtime_error(o->right + ": cannot read the image");
    if (gt.empty()) throw std::runtime_error(o->ground_truth + ": cannot read the image");
    if (left.size() != gt.size() || right.size() != left.size()) {
      throw std::runtime_error("eval-stereo: LEFT, RIGHT and GT must have one size");
    }
    perception::DisparityMatcher matcher(o->config);
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Mat disparity = matcher.compute(left, right);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const perception::DisparityScores s = perception::score_disparity(disparity, gt, o->gt_scale);
    std::printf("bad1: %.2f\nbad2: %.2f\ndensity: %.2f\ntime_ms: %.0f\n", s.bad1_percent, s.bad2_percent,
                s.density_percent, ms);
    return 0;
  };
}

}  // namespace vfix::tools
