#include "vfix/sim/operator_eyes.hpp"

#include <cmath>
#include <stdexcept>

#include "vfix/sim/stereo_camera.hpp"
#include "vfix/sim/world.hpp"

namespace vfix::sim {

using Eigen::Vector3d;

OperatorEyes::OperatorEyes(const EyesConfig& config) : config_(config), rng_(config.seed * 40503u + 7) {
  if (!(config.glance_hz > 0) || !(config.reaction_s >= 0) || !(config.lateral_sd_rad >= 0) ||
      !(config.depth_bias_sd_m >= 0) || !(config.depth_noise_sd_m >= 0)) {
    throw std::invalid_argument("OperatorEyes: glance rate > 0, reaction time and error sizes >= 0");
  }
}

OperatorEyes::PartErrors& OperatorEyes::errors_of(int part_id) {
  for (PartErrors& e : errors_)
    if (e.part_id == part_id) return e;
  // First sight of a part: its errors for the whole trial.
  PartErrors e;
  e.part_id = part_id;
  e.depth_bias_m = config_.depth_bias_sd_m * unit_(rng_);
  e.size_error = config_.size_error_sd * unit_(rng_);
  if (errors_.size() < errors_.capacity()) {
    errors_.push_back(e);
    return errors_[errors_.size() - 1];
  }
  overflow_ = e;  // more parts than any table holds: drawn afresh for each sight
  return overflow_;
}

double OperatorEyes::depth_bias_m(int part_id) { return errors_of(part_id).depth_bias_m; }

void OperatorEyes::show(const ImageContent& image) {
  if (monitor_count_ == monitor_.size()) {  // the oldest frame has long left the screen
    monitor_first_ = (monitor_first_ + 1) % monitor_.size();
    --monitor_count_;
  }
  monitor_[(monitor_first_ + monitor_count_) % monitor_.size()] = image;
  ++monitor_count_;
}

void OperatorEyes::glance(const ImageContent& image, Percept* p) {
  p->capture_s = image.capture_s;
  p->parts.clear();
  for (const ImageItem& item : image.items) {
    const double range = item.p_camera_m.norm();
    if (!(range > 1e-6)) continue;
    const PartErrors& errors = errors_of(item.part_id);
    const Vector3d ray = item.p_camera_m / range;
    // Two directions across the ray.
    const Vector3d across_a = ray.unitOrthogonal(), across_b = ray.cross(across_a);
    const double along = errors.depth_bias_m + config_.depth_noise_sd_m * unit_(rng_);
    const double sd_across = config_.lateral_sd_rad * range;
    ImageItem seen;
    seen.part_id = item.part_id;
    seen.p_camera_m =
        item.p_camera_m + along * ray + sd_across * unit_(rng_) * across_a + sd_across * unit_(rng_) * across_b;
    seen.height_m = item.height_m > 0 ? item.height_m * (1.0 + errors.size_error) : 0.0;
    p->parts.push_back(seen);
  }
}

bool OperatorEyes::update(double t_s) {
  if (t_s + 1e-12 >= next_glance_s_) {
    next_glance_s_ = t_s + 1.0 / config_.glance_hz;
    // The newest image the monitor shows now; older ones are gone from the screen.
    std::size_t shown = 0;
    while (shown < monitor_count_ && monitor_[(monitor_first_ + shown) % monitor_.size()].display_s <= t_s + 1e-12)
      ++shown;
    if (shown > 0) {
      monitor_first_ = (monitor_first_ + shown - 1) % monitor_.size();
      monitor_count_ -= shown - 1;
      if (pending_count_ == pending_.size()) {  // cannot happen at a few glances per reaction time
        pending_first_ = (pending_first_ + 1) % pending_.size();
        --pending_count_;
      }
      Percept& p = pending_[(pending_first_ + pending_count_) % pending_.size()];
      glance(monitor_[monitor_first_], &p);
      p.known_s = t_s + config_.reaction_s;
      ++pending_count_;
    }
  }
  bool fresh = false;
  while (pending_count_ > 0 && pending_[pending_first_].known_s <= t_s + 1e-12) {
    latest_ = pending_[pending_first_];
    has_latest_ = true;
    pending_first_ = (pending_first_ + 1) % pending_.size();
    --pending_count_;
    fresh = true;
  }
  return fresh;
}

ImageContent what_the_left_image_shows(const SimWorld& world, const StereoRigSpec& rig, double t_s,
                                       double video_delay_s) {
  ImageContent image;
  image.capture_s = t_s;
  image.display_s = t_s + video_delay_s;
  const Eigen::Isometry3d T_base_camera = world.T_base_camera();
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  const double f = 0.5 * rig.height / std::tan(0.5 * rig.fovy_deg * M_PI / 180.0);
  const auto shown = [&](int id, const Vector3d& p_base, double margin_px, double height) {
    const Vector3d p = T_camera_base * p_base;
    if (p.z() < 0.05) return;
    const double u = 0.5 * rig.width + f * p.x() / p.z(), v = 0.5 * rig.height + f * p.y() / p.z();
    if (u < margin_px || v < margin_px || u > rig.width - margin_px || v > rig.height - margin_px) return;
    if (!world.line_of_sight(T_base_camera.translation(), p_base, id)) return;
    ImageItem item;
    item.part_id = id;
    item.p_camera_m = p;
    item.height_m = height;
    image.items.push_back(item);
  };
  for (const SimBolt& b : world.scene().bolts) {
    // A person judges a bolt by its head: the head's top centre, at least half a head inside.
    const Eigen::Isometry3d T = world.T_base_bolt(b.id);
    const Vector3d top = T * Vector3d(0, 0, b.height_m());
    const double margin = f * 0.5 * b.head_width_m / std::max(0.05, (T_camera_base * top).z());
    shown(b.id, top, margin, b.height_m());
  }
  const SimFixture& fx = world.scene().fixture;
  const double fixture_margin = f * 0.5 * fx.size_y_m / std::max(0.05, (T_camera_base * fx.top_centre_base()).z());
  shown(fx.id, fx.top_centre_base(), fixture_margin, 0.0);
  return image;
}

}  // namespace vfix::sim
