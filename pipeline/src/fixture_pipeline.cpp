#include "vfix/pipeline/fixture_pipeline.hpp"

#include <octomap/OcTree.h>

#include <fstream>
#include <stdexcept>

#include "vfix/constraints/occupancy.hpp"

#include "vfix/pipeline/part_pipeline.hpp"

namespace vfix::pipeline {

struct FixturePublisher::Impl {
  Impl(const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& o,
       const std::string& csv_path)
      : builder(task), out(o), csv_path(csv_path), csv(csv_path) {}
  constraints::FixtureSetBuilder builder;
  core::SnapshotChannel<constraints::FixtureSet>& out;
  std::string csv_path;
  std::ofstream csv;
};

FixturePublisher::FixturePublisher(const constraints::TaskConfig& task,
                                   core::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv)
    : impl_(std::make_unique<Impl>(task, out, fixtures_csv)) {
  if (!impl_->csv) throw std::runtime_error(fixtures_csv + ": cannot write");
  impl_->csv << "stamp,version,track_id,class,x,y,z,role_free,role_holding\n" << std::flush;
  if (!impl_->csv) throw std::runtime_error(fixtures_csv + ": cannot write (disk full?)");
}

FixturePublisher::~FixturePublisher() = default;

std::shared_ptr<const constraints::FixtureSet> FixturePublisher::publish(const constraints::PartSet& parts,
                                                                         const octomap::OcTree* scene) {
  Impl& s = *impl_;
  std::shared_ptr<const constraints::FixtureSet> fixtures = s.builder.build(parts, scene);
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

struct FixturePipeline::Impl {
  Impl(const perception::StereoCalibration& calibration, const perception::DetectorConfig& d,
       const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& o,
       const std::string& csv_path)
      : parts(calibration, d), publisher(task, o, csv_path) {
    if (task.occupancy.enabled) tree = std::make_unique<octomap::OcTree>(0.5 * task.occupancy.cell_m);
  }
  PartPipeline parts;
  FixturePublisher publisher;
  std::unique_ptr<octomap::OcTree> tree;
  std::vector<Eigen::Vector3d> cut;
  const constraints::PartSet* last_parts = nullptr;  // PartPipeline's, valid until its next frame
};

FixturePipeline::FixturePipeline(const perception::StereoCalibration& calibration,
                                 const perception::DetectorConfig& detector, const constraints::TaskConfig& task,
                                 core::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv)
    : impl_(std::make_unique<Impl>(calibration, detector, task, out, fixtures_csv)) {}

FixturePipeline::~FixturePipeline() = default;

std::shared_ptr<const constraints::FixtureSet> FixturePipeline::process(double stamp_s, const cv::Mat& left,
                                                                        const cv::Mat& right,
                                                                        const Eigen::Isometry3d& T) {
  Impl& s = *impl_;
  const constraints::PartSet& parts = s.parts.process(stamp_s, left, right, T);
  s.last_parts = &parts;
  if (s.tree) {
    s.cut.clear();
    for (const Eigen::Vector3f& p : s.parts.last_result().cut_points_base) s.cut.push_back(p.cast<double>());
    constraints::insert_into_occupancy_tree(*s.tree, s.cut, T.translation(), 2.0);
  }
  return s.publisher.publish(parts, s.tree.get());
}

const octomap::OcTree* FixturePipeline::scene_octree() const noexcept { return impl_->tree.get(); }

const constraints::PartSet& FixturePipeline::last_parts() const noexcept {
  static const constraints::PartSet none;
  return impl_->last_parts ? *impl_->last_parts : none;
}

const perception::FrameResult& FixturePipeline::last_result() const noexcept { return impl_->parts.last_result(); }

}  // namespace vfix::pipeline
