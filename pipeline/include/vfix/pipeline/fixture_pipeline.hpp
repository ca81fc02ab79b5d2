#pragma once
// From a stereo pair to published virtual fixtures, on the perception thread: detect the parts,
// track them (misses counted only for parts that should have been in full view), build the
// FixtureSet of the confirmed tracks, publish it and append it to fixtures.csv. When the task
// enables the occupancy fixture, every frame's height-cut cloud is also inserted into one octree
// of the scene above the table (rays from the camera clear what moved), and the FixtureSet carries
// its distance grid, known parts cut out. Shared by the simulated and the live session; never
// called from the 1 kHz loop.

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/part.hpp"
#include "vfix/constraints/task_config.hpp"
#include "vfix/core/snapshot_channel.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace octomap {
class OcTree;
}

namespace vfix::pipeline {

/// Parts in, fixtures out: builds each PartSet's FixtureSet (with the scene octree's field when
/// given one), publishes it to the loop and appends it to fixtures.csv. What the session does with
/// parts, whether its own perception thread found them or a PartSet came over the network.
class FixturePublisher {
 public:
  /// Writes fixtures.csv's header (stamp,version,track_id,class,x,y,z,role_free,role_holding);
  /// throws std::runtime_error naming the file when it cannot be written.
  FixturePublisher(const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& out,
                   const std::string& fixtures_csv);
  ~FixturePublisher();
  std::shared_ptr<const constraints::FixtureSet> publish(const constraints::PartSet& parts,
                                                         const octomap::OcTree* scene = nullptr);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class FixturePipeline {
 public:
  /// Writes fixtures.csv's header (stamp,version,track_id,class,x,y,z,role_free,role_holding);
  /// throws std::runtime_error naming the file when it cannot be written.
  FixturePipeline(const perception::StereoCalibration& calibration, const perception::DetectorConfig& detector,
                  const constraints::TaskConfig& task, core::SnapshotChannel<constraints::FixtureSet>& out,
                  const std::string& fixtures_csv);
  ~FixturePipeline();

  /// One frame: raw stereo images captured at stamp_s with the left optical frame at
  /// T_base_camera. Publishes and returns the new FixtureSet.
  std::shared_ptr<const constraints::FixtureSet> process(double stamp_s, const cv::Mat& left, const cv::Mat& right,
                                                         const Eigen::Isometry3d& T_base_camera);
  /// The scene octree so far; null without the occupancy fixture. Same thread as process().
  const octomap::OcTree* scene_octree() const noexcept;
  /// The last frame's confirmed parts (empty before the first) and detector output (cut cloud,
  /// stage times), valid until the next process(). Same thread as process().
  const constraints::PartSet& last_parts() const noexcept;
  const perception::FrameResult& last_result() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::pipeline
