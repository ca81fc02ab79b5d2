#pragma once
// From a stereo pair to the parts of the scene: detect, then track (a miss counts only for a part
// that should have been in full view), then the confirmed tracks as a PartSet. What the camera side
// computes, whether the fixtures are built beside it (FixturePipeline) or on another machine
// (vfix perception-node). Never called from the 1 kHz loop.

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core.hpp>

#include "vfix/constraints/part.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::pipeline {

class PartPipeline {
 public:
  PartPipeline(const perception::StereoCalibration& calibration, const perception::DetectorConfig& detector);
  ~PartPipeline();

  /// One frame: raw (or rectified, as the calibration says) stereo images captured at stamp_s
  /// with the left optical frame at T_base_camera. Returns the confirmed parts, stamped stamp_s,
  /// with the table plane of the last frame that found it.
  const constraints::PartSet& process(double stamp_s, const cv::Mat& left, const cv::Mat& right,
                                      const Eigen::Isometry3d& T_base_camera);
  /// The last frame's detector output (detections, cut cloud, stage times).
  const perception::FrameResult& last_result() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::pipeline
