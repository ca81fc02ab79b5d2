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

double OperatorEyes::depth_bias_m(int part_id) {
  auto it = bias_.find(part_id);
  if (it == bias_.end()) it = bias_.emplace(part_id, config_.depth_bias_sd_m * unit_(rng_)).first;
  return it->second;
}

void OperatorEyes::show(ImageContent image) {
  monitor_.push_back(std::move(image));
  // The monitor keeps a few frames: the one on screen and those the video delay holds back.
  while (monitor_.size() > 64) monitor_.pop_front();
}

Percept OperatorEyes::glance(const ImageContent& image) {
  Percept p;
  p.capture_s = image.capture_s;
  for (const ImageItem& item : image.items) {
    const double range = item.p_camera_m.norm();
    if (!(range > 1e-6)) continue;
    const Vector3d ray = item.p_camera_m / range;
    // Two directions across the ray.
    const Vector3d across_a = ray.unitOrthogonal(), across_b = ray.cross(across_a);
    const double along = depth_bias_m(item.part_id) + config_.depth_noise_sd_m * unit_(rng_);
    const double sd_across = config_.lateral_sd_rad * range;
    p.p_camera_m[item.part_id] =
        item.p_camera_m + along * ray + sd_across * unit_(rng_) * across_a + sd_across * unit_(rng_) * across_b;
    if (item.height_m > 0) {
      auto it = size_error_.find(item.part_id);
      if (it == size_error_.end()) it = size_error_.emplace(item.part_id, config_.size_error_sd * unit_(rng_)).first;
      p.height_m[item.part_id] = item.height_m * (1.0 + it->second);
    }
  }
  return p;
}

bool OperatorEyes::update(double t_s) {
  if (t_s + 1e-12 >= next_glance_s_) {
    next_glance_s_ = t_s + 1.0 / config_.glance_hz;
    // The newest image the monitor shows now.
    const ImageContent* on_screen = nullptr;
    for (const ImageContent& image : monitor_)
      if (image.display_s <= t_s + 1e-12) on_screen = &image;
    if (on_screen) {
      Percept p = glance(*on_screen);
      p.known_s = t_s + config_.reaction_s;
      pending_.push_back(std::move(p));
    }
    while (!monitor_.empty() && on_screen && &monitor_.front() != on_screen) monitor_.pop_front();
  }
  bool fresh = false;
  while (!pending_.empty() && pending_.front().known_s <= t_s + 1e-12) {
    latest_known_ = std::move(pending_.front());
    pending_.pop_front();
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
    image.items.push_back({id, p, height});
  };
  for (const SimBolt& b : world.scene().bolts) {
    // A person judges a bolt by its head: the head's top centre, at least half a head inside.
    const Eigen::Isometry3d T = world.T_base_bolt(b.id);
    const Vector3d top = T * Vector3d(0, 0, b.height_m());
    const double margin = f * 0.5 * b.head_across_flats_m / std::max(0.05, (T_camera_base * top).z());
    shown(b.id, top, margin, b.height_m());
  }
  const SimFixture& fx = world.scene().fixture;
  const double fixture_margin = f * 0.5 * fx.size_y_m / std::max(0.05, (T_camera_base * fx.top_centre_base()).z());
  shown(fx.id, fx.top_centre_base(), fixture_margin, 0.0);
  return image;
}

}  // namespace vfix::sim
