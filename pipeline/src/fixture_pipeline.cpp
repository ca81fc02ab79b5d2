#include "vfix/pipeline/fixture_pipeline.hpp"

#include <octomap/OcTree.h>

#include <stdexcept>

#include "vfix/constraints/occupancy.hpp"

#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/part_tracker.hpp"

namespace vfix::pipeline {

struct FixturePipeline::Impl {
  Impl(const perception::StereoCalibration& calibration, const perception::DetectorConfig& d,
       const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& o,
       const std::string& csv_path)
      : config(d), detector(calibration, d), builder(task), out(o), csv_path(csv_path), csv(csv_path) {
    // Voxels of half the distance grid's cell: the grid interpolates between them.
    if (task.occupancy.enabled) tree = std::make_unique<octomap::OcTree>(0.5 * task.occupancy.cell_m);
  }
  perception::DetectorConfig config;
  perception::PartDetector detector;
  perception::PartTracker tracker;
  constraints::FixtureSetBuilder builder;
  core::SnapshotChannel<constraints::FixtureSet>& out;
  std::string csv_path;
  std::ofstream csv;
  std::unique_ptr<octomap::OcTree> tree;
  std::vector<Eigen::Vector3d> cut;
  Eigen::Vector4d table_plane_base = Eigen::Vector4d::Zero();  // the last frame's that found it
};

FixturePipeline::FixturePipeline(const perception::StereoCalibration& calibration,
                                 const perception::DetectorConfig& detector, const constraints::TaskConfig& task,
                                 core::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv)
    : impl_(std::make_unique<Impl>(calibration, detector, task, out, fixtures_csv)) {
  if (!impl_->csv) throw std::runtime_error(fixtures_csv + ": cannot write");
  impl_->csv << "stamp,version,track_id,class,x,y,z,role_free,role_holding\n" << std::flush;
  if (!impl_->csv) throw std::runtime_error(fixtures_csv + ": cannot write (disk full?)");
}

FixturePipeline::~FixturePipeline() = default;

std::shared_ptr<const constraints::FixtureSet> FixturePipeline::process(double stamp_s, const cv::Mat& left,
                                                                        const cv::Mat& right,
                                                                        const Eigen::Isometry3d& T) {
  Impl& s = *impl_;
  const perception::FrameResult result = s.detector.detect(left, right, T);
  // A bolt's head, or the fixture block: the extent that must be in view for a detection.
  s.tracker.update(result.detections, [&](const perception::Track& t) {
    return s.detector.expects_to_see(t.p_base, T, t.class_name == s.config.fixture_class ? 0.045 : 0.015);
  });
  if (s.tree) {
    s.cut.clear();
    for (const Eigen::Vector3f& p : result.cut_points_base) s.cut.push_back(p.cast<double>());
    constraints::insert_into_occupancy_tree(*s.tree, s.cut, T.translation(), 2.0);
  }
  if (result.table_found) s.table_plane_base = result.table_plane_base;
  constraints::PartSet parts = s.tracker.confirmed_parts(stamp_s);
  parts.table_plane_base = s.table_plane_base;
  std::shared_ptr<const constraints::FixtureSet> fixtures = s.builder.build(parts, s.tree.get());
  s.out.publish(fixtures);
  for (const constraints::Fixture& f : fixtures->fixtures()) {
    s.csv << fixtures->stamp_s() << "," << fixtures->version() << "," << f.track_id << "," << f.class_name << ","
          << f.p_base.x() << "," << f.p_base.y() << "," << f.p_base.z() << "," << constraints::to_string(f.role_free)
          << "," << constraints::to_string(f.role_holding) << "\n";
  }
  // Flushed every frame (the perception thread's rate, never the loop's): a failed write is
  // known at once, and a crash loses at most one frame's rows.
  s.csv.flush();
  if (!s.csv) throw std::runtime_error(s.csv_path + ": writing the fixtures failed (disk full?)");
  return fixtures;
}

const octomap::OcTree* FixturePipeline::scene_octree() const noexcept { return impl_->tree.get(); }

}  // namespace vfix::pipeline
