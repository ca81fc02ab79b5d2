#include "vfix/sim/operator_eyes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "vfix/sim/stereo_camera.hpp"
#include "vfix/sim/world.hpp"

namespace vfix::sim {

using Eigen::Vector3d;

OperatorEyes::OperatorEyes(const EyesConfig& config) : config_(config), rng_(seeded_engine(config.seed, 0x65796573u)) {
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

namespace {

std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

double unit_interval(std::uint64_t bits) noexcept { return (static_cast<double>(bits >> 11) + 0.5) * 0x1.0p-53; }

}  // namespace

OperatorEyes::PartErrors OperatorEyes::errors_of_mark(int mark_id) const noexcept {
  // Box-Muller on two uniforms hashed from the eyes' seed and the mark: the same mark gets the
  // same errors at every sight, as a part does.
  const std::uint64_t h =
      splitmix64((static_cast<std::uint64_t>(config_.seed) << 32) ^ static_cast<std::uint32_t>(mark_id));
  const double r = std::sqrt(-2.0 * std::log(unit_interval(h))), a = 2.0 * M_PI * unit_interval(splitmix64(h));
  PartErrors e;
  e.part_id = mark_id;
  e.depth_bias_m = config_.depth_bias_sd_m * r * std::cos(a);
  return e;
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
    const PartErrors errors = item.table_mark ? errors_of_mark(item.part_id) : errors_of(item.part_id);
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
    seen.table_mark = item.table_mark;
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

namespace {

constexpr int kMarkIdBase = 1 << 24;

/// Where the table mark of grid cell (i, j) lies on the table top, base frame.
Vector3d table_mark_base(const SimScene& scene, int i, int j) {
  const std::uint64_t h =
      splitmix64((static_cast<std::uint64_t>(scene.texture_seed) << 40) ^
                 (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 20) ^ static_cast<std::uint32_t>(j));
  const double s = kTableMarkSpacingM;
  return Vector3d((i + 0.15 + 0.7 * unit_interval(h)) * s, (j + 0.15 + 0.7 * unit_interval(splitmix64(h))) * s,
                  scene.table_height_m);
}

void add_table_marks(const SimWorld& world, const StereoRigSpec& rig, double f, ImageContent* image) {
  const SimScene& scene = world.scene();
  const Eigen::Isometry3d T_base_camera = world.T_base_camera();
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  const Vector3d eye = T_base_camera.translation();
  // The table the image can show: where its corner rays meet the table top, none farther than
  // the eyes resolve the grain (0.8 m), within the table's edges.
  constexpr double kFarthestM = 0.8, kMarginPx = 10;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = Eigen::Vector2d::Constant(-INFINITY);
  for (const double u : {0.0, 1.0 * rig.width})
    for (const double v : {0.0, 1.0 * rig.height}) {
      const Vector3d ray =
          (T_base_camera.linear() * Vector3d((u - 0.5 * rig.width) / f, (v - 0.5 * rig.height) / f, 1)).normalized();
      double range = kFarthestM;
      if (ray.z() < -1e-6) range = std::min(range, (scene.table_height_m - eye.z()) / ray.z());
      const Eigen::Vector2d xy = (eye + range * ray).head<2>();
      lo = lo.cwiseMin(xy);
      hi = hi.cwiseMax(xy);
    }
  lo = lo.cwiseMax(scene.table_centre_xy - Eigen::Vector2d::Constant(SimScene::kTableHalfWidthM));
  hi = hi.cwiseMin(scene.table_centre_xy + Eigen::Vector2d::Constant(SimScene::kTableHalfWidthM));
  if (!(eye.z() > scene.table_height_m) || lo.x() >= hi.x() || lo.y() >= hi.y()) return;

  struct Candidate {
    double off_centre_px2;
    int i, j;
  };
  std::array<Candidate, 1024> candidates;
  std::size_t n = 0;
  const int i0 = static_cast<int>(std::floor(lo.x() / kTableMarkSpacingM)),
            i1 = static_cast<int>(std::floor(hi.x() / kTableMarkSpacingM));
  const int j0 = static_cast<int>(std::floor(lo.y() / kTableMarkSpacingM)),
            j1 = static_cast<int>(std::floor(hi.y() / kTableMarkSpacingM));
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1 && n < candidates.size(); ++j) {
      const Vector3d p = T_camera_base * table_mark_base(scene, i, j);
      if (p.z() < 0.05 || p.norm() > kFarthestM) continue;
      const double du = f * p.x() / p.z(), dv = f * p.y() / p.z();
      if (std::abs(du) > 0.5 * rig.width - kMarginPx || std::abs(dv) > 0.5 * rig.height - kMarginPx) continue;
      candidates[n++] = {du * du + dv * dv, i, j};
    }
  std::sort(candidates.begin(), candidates.begin() + n,
            [](const Candidate& a, const Candidate& b) { return a.off_centre_px2 < b.off_centre_px2; });
  std::size_t marks = 0;
  for (std::size_t k = 0; k < n && k < 4 * kMaxTableMarks && marks < kMaxTableMarks; ++k) {
    const Vector3d p_base = table_mark_base(scene, candidates[k].i, candidates[k].j);
    // Aimed a millimetre above the top, so the table itself does not count as what hides it.
    if (!world.line_of_sight(eye, p_base + Vector3d(0, 0, 0.001), -1)) continue;
    ImageItem item;
    item.part_id = kMarkIdBase + (candidates[k].i + 2048) * 4096 + (candidates[k].j + 2048);
    item.p_camera_m = T_camera_base * p_base;
    item.table_mark = true;
    image->items.push_back(item);
    ++marks;
  }
}

}  // namespace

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
  add_table_marks(world, rig, f, &image);
  return image;
}

}  // namespace vfix::sim
