#include "vfix/perception/part_tracker.hpp"

#include <algorithm>
#include <stdexcept>
#include <tuple>

namespace vfix::perception {

PartTracker::PartTracker(const TrackerConfig& config) : config_(config) {
  if (!(config.gate_m > 0) || !(config.smoothing > 0 && config.smoothing <= 1) || !(config.jump_m > 0) ||
      config.confirm_after < 1 || config.drop_after_misses < 1) {
    throw std::invalid_argument(
        "PartTracker: gate > 0, 0 < smoothing <= 1, confirm_after >= 1, drop_after_misses >= 1");
  }
}

std::vector<int> PartTracker::update(const std::vector<Detection>& detections,
                                     const std::function<bool(const Track&)>& expected_visible) {
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;  // distance, track, detection
  for (std::size_t t = 0; t < tracks_.size(); ++t)
    for (std::size_t d = 0; d < detections.size(); ++d) {
      if (tracks_[t].class_name != detections[d].class_name) continue;
      const double dist = (tracks_[t].p_base - detections[d].p_base).norm();
      if (dist <= config_.gate_m) pairs.emplace_back(dist, t, d);
    }
  std::sort(pairs.begin(), pairs.end());
  std::vector<int> ids(detections.size(), -1);
  std::vector<bool> track_used(tracks_.size(), false);
  for (const auto& [dist, t, d] : pairs) {
    if (track_used[t] || ids[d] >= 0) continue;
    track_used[t] = true;
    Track& track = tracks_[t];
    const bool moved = dist > config_.jump_m;
    track.p_base += (moved ? 1.0 : config_.smoothing) * (detections[d].p_base - track.p_base);
    ++track.hits;
    track.misses = 0;
    if (detections[d].T_base_part) {
      track.T_base_part = detections[d].T_base_part;
      track.mesh = detections[d].mesh;
    }
    track.confirmed = track.confirmed || track.hits >= config_.confirm_after;
    ids[d] = track.id;
  }
  for (std::size_t t = 0; t < track_used.size(); ++t) {
    if (!track_used[t] && (!expected_visible || expected_visible(tracks_[t]))) ++tracks_[t].misses;
  }
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) { return t.misses >= config_.drop_after_misses; }),
                tracks_.end());
  for (std::size_t d = 0; d < detections.size(); ++d) {
    if (ids[d] >= 0) continue;
    Track track;
    track.id = next_id_++;
    track.class_name = detections[d].class_name;
    track.p_base = detections[d].p_base;
    track.hits = 1;
    track.confirmed = config_.confirm_after <= 1;
    track.T_base_part = detections[d].T_base_part;
    track.mesh = detections[d].mesh;
    ids[d] = track.id;
    tracks_.push_back(track);
  }
  return ids;
}

constraints::PartSet PartTracker::confirmed_parts(double stamp_s) const {
  constraints::PartSet set;
  set.stamp_s = stamp_s;
  for (const Track& t : tracks_) {
    if (!t.confirmed) continue;
    constraints::Part p;
    p.track_id = t.id;
    p.class_name = t.class_name;
    p.p_base = t.p_base;
    if (t.T_base_part && t.mesh) {
      p.T_base_part = t.T_base_part;
      p.mesh = t.mesh;
    }
    set.parts.push_back(p);
  }
  return set;
}

}  // namespace vfix::perception
