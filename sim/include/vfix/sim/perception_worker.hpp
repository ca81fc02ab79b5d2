#pragma once
// The camera and perception side of the simulated session, on a thread of its own: renders the
// eye-in-hand stereo pair of a world state, runs the detector and the tracker, builds the
// FixtureSet and publishes it. The loop side hands frames over wait-free (offer, through a
// LatestValue mailbox); a frame that arrives while the worker is busy replaces the waiting one
// (counted as dropped), never queued.

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/task_config.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/snapshot_channel.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/sim/world.hpp"

namespace vfix::sim {

/// What else happens with each frame, on the worker's thread (the simulated session on ROS): the
/// rendered pair is shown to the outside, and the parts found are told; or the parts come from
/// outside altogether (another process's detector), and whoever delivers them calls
/// mark_processed().
struct PerceptionHooks {
  std::function<void(double stamp_s, const cv::Mat& left, const cv::Mat& right, const Eigen::Isometry3d& T_base_tool)>
      on_frame;
  std::function<void(double stamp_s, const constraints::PartSet& parts, const constraints::FixtureSet& fixtures,
                     const perception::FrameResult& result)>
      on_parts;
  bool detect = true;  ///< false: render and hand on only; the FixtureSets come from elsewhere.
  /// After each frame: its left image with the camera and tool poses it was taken at, and the
  /// FixtureSet built from it (null when this worker does not detect).
  std::function<void(double stamp_s, const cv::Mat& left, const Eigen::Isometry3d& T_base_camera,
                     const Eigen::Isometry3d& T_base_tool, const constraints::FixtureSet* fixtures)>
      on_view;
};

struct PerceptionStats {
  std::int64_t frames = 0, dropped = 0;  ///< Processed (each one published), and dropped unprocessed.
  double render_ms_median = 0, detect_ms_median = 0;
};

class PerceptionWorker {
 public:
  /// Loads the world's MJCF for rendering and starts the thread; `first_frame_png` (optional)
  /// receives the first left image. `fixtures_csv`: every published
  /// FixtureSet is written there, one row per fixture (header
  /// stamp,version,track_id,class,x,y,z,role_free,role_holding; stamp: the images' capture time).
  PerceptionWorker(const sim::SimWorld& world, const sim::StereoRigSpec& rig,
                   const perception::DetectorConfig& detector, const constraints::TaskConfig& task,
                   core::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv,
                   const std::string& first_frame_png = {}, PerceptionHooks hooks = {});
  ~PerceptionWorker();
  PerceptionWorker(const PerceptionWorker&) = delete;
  PerceptionWorker& operator=(const PerceptionWorker&) = delete;

  /// Loop side, wait-free and allocation-free: the world's state at `stamp_s` as the next frame.
  void offer(double stamp_s, const sim::SimWorld& world) noexcept;
  /// Lock-stepped sessions: blocks until the frame stamped `stamp_s` has been processed, or the
  /// worker failed (true), or `timeout_s` of wall time has passed (false).
  bool wait_processed(double stamp_s, double timeout_s = 1e9) const;
  /// The fixtures of the frame stamped `stamp_s` are published (hooks.detect false: by whoever
  /// delivers them). Any thread.
  void mark_processed(double stamp_s) noexcept;
  /// Stops and joins the thread (the destructor does too); stats() and error() after this.
  void stop();
  /// An error from the worker thread (it stops processing on the first), empty when none.
  std::string error() const;
  bool failed() const noexcept { return failed_.load(std::memory_order_acquire); }
  PerceptionStats stats() const;

 private:
  void run();

  struct Frame {
    double stamp_s = 0;
    Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity(), T_base_tool = Eigen::Isometry3d::Identity();
    std::vector<double> qpos;
  };

  std::string mjcf_;
  sim::StereoRigSpec rig_;
  perception::DetectorConfig detector_config_;
  constraints::TaskConfig task_;
  core::SnapshotChannel<constraints::FixtureSet>& out_;
  std::string fixtures_csv_path_;  // written by the worker thread's pipeline
  std::string first_frame_png_;    // the left image of the first frame, for the record
  PerceptionHooks hooks_;
  Frame offered_;  // the loop side's frame, sized at construction
  std::unique_ptr<core::LatestValue<Frame>> mailbox_;
  std::atomic<double> processed_stamp_{-1.0};
  std::atomic<bool> running_{true}, failed_{false};
  std::atomic<std::int64_t> dropped_{0};
  std::string error_;
  std::vector<double> render_ms_, detect_ms_;
  std::int64_t frames_ = 0;
  std::thread thread_;
};

}  // namespace vfix::sim
