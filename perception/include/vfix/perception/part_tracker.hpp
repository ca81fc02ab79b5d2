#pragma once
// Parts over frames: stable ids, smoothed positions, confirmation and loss (base frame).

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vfix/constraints/part.hpp"
#include "vfix/perception/part_detector.hpp"

namespace vfix::perception {

struct TrackerConfig {
  double gate_m = 0.015;      ///< A detection farther than this from a track starts a new one.
  double smoothing = 0.5;     ///< Weight of a new detection in the track's position (1: no smoothing).
  double jump_m = 0.003;      ///< A detection this far from its track moves the track at once (the
                              ///< part was moved): smoothing is for noise, not for motion.
  int confirm_after = 2;      ///< Detections before a track is confirmed (becomes a fixture).
  int drop_after_misses = 3;  ///< Frames without a detection before a track is dropped.
};

struct Track {
  int id = 0;
  std::string class_name;
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();
  int hits = 0, misses = 0;
  bool confirmed = false;
  std::optional<Eigen::Isometry3d> T_base_part;           ///< The latest CAD pose, if any.
  std::shared_ptr<const constraints::TriangleMesh> mesh;  ///< Its model.
};

class PartTracker {
 public:
  explicit PartTracker(const TrackerConfig& config = {});

  /// Associates a frame's detections with the tracks (same class, within the gate, nearest pairs
  /// first) and returns each detection's track id, in order. Unmatched detections start tracks;
  /// tracks missed too often are dropped. With `expected_visible`, an unmatched track counts a
  /// miss only where the predicate says the frame should have shown it (see
  /// PartDetector::expects_to_see); elsewhere it is kept as it was.
  std::vector<int> update(const std::vector<Detection>& detections,
                          const std::function<bool(const Track&)>& expected_visible = {});

  const std::vector<Track>& tracks() const { return tracks_; }
  /// The confirmed tracks as parts for the constraints library (with their CAD pose and mesh,
  /// which become mesh fixtures where the class repels).
  constraints::PartSet confirmed_parts(double stamp_s) const;

 private:
  TrackerConfig config_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
};

}  // namespace vfix::perception
