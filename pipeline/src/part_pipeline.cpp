#include "vfix/pipeline/part_pipeline.hpp"

#include "vfix/perception/part_tracker.hpp"

namespace vfix::pipeline {

struct PartPipeline::Impl {
  Impl(const perception::StereoCalibration& calibration, const perception::DetectorConfig& d)
      : config(d), detector(calibration, d) {}
  perception::DetectorConfig config;
  perception::PartDetector detector;
  perception::PartTracker tracker;
  perception::FrameResult result;
  constraints::PartSet parts;
  Eigen::Vector4d table_plane_base = Eigen::Vector4d::Zero();  // the last frame's that found it
};

PartPipeline::PartPipeline(const perception::StereoCalibration& calibration, const perception::DetectorConfig& detector)
    : impl_(std::make_unique<Impl>(calibration, detector)) {}

PartPipeline::~PartPipeline() = default;

const constraints::PartSet& PartPipeline::process(double stamp_s, const cv::Mat& left, const cv::Mat& right,
                                                  const Eigen::Isometry3d& T) {
  Impl& s = *impl_;
  s.result = s.detector.detect(left, right, T);
  s.tracker.update(s.result.detections, [&](const perception::Track& t) {
    // A fixture is seen when its whole footprint is in view, a bolt when its head is.
    return s.detector.expects_to_see(t.p_base, T, t.class_name == s.config.fixture_class ? 0.045 : 0.015);
  });
  if (s.result.table_found) s.table_plane_base = s.result.table_plane_base;
  s.parts = s.tracker.confirmed_parts(stamp_s);
  s.parts.table_plane_base = s.table_plane_base;
  return s.parts;
}

const perception::FrameResult& PartPipeline::last_result() const noexcept { return impl_->result; }

}  // namespace vfix::pipeline
