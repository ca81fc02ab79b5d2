// The bolts' full-resolution measurement: each candidate's top again in a small region, the
// strict shape test, the shank's end above a head on the table, and CAD registration (see
// part_detector_impl.hpp; the clusters that make the candidates are in part_detector.cpp).
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "part_detector_impl.hpp"

namespace vfix::perception {

namespace {

// The radius of a cluster's points around the top's axis, in bands of height below the top.
std::vector<Vector3d> side_profile(const std::vector<Vector3d>& points, const Vector3d& top_centre,
                                   const TablePlane& table) {
  constexpr double kBandM = 0.004;
  const double top = table.height(top_centre);
  const Eigen::Vector2d axis = table.coords(top_centre);
  std::map<int, std::vector<double>> radii;
  for (const Vector3d& p : points) {
    const double below = top - table.height(p);
    if (below < 0) continue;
    radii[static_cast<int>(below / kBandM)].push_back((table.coords(p) - axis).norm());
  }
  std::vector<Vector3d> out;
  for (auto& [band, r] : radii) {
    std::sort(r.begin(), r.end());
    out.emplace_back(top - (band + 0.5) * kBandM, r[std::min(r.size() - 1, static_cast<std::size_t>(0.9 * r.size()))],
                     static_cast<double>(r.size()));
  }
  return out;
}

}  // namespace

namespace detail {

BoltTest rejection(const TopFace& top, const char* stage, std::string reason) {
  BoltTest r;
  r.p_base = top.centre;
  r.stage = stage;
  r.reason = std::move(reason);
  r.height_m = top.height;
  r.top_width_m = top.extent;
  r.shoulder_m = top.shoulder;
  r.rectangularity = top.rectangularity;
  return r;
}

}  // namespace detail

// A candidate's top again at full resolution, in a small region around its head with a band from
// the table to just above the head: the coarse grid finds, the fine one measures and applies the
// strict shape test.
std::optional<Detection> PartDetector::Impl::measure_bolt(const Candidate& candidate, const Eigen::Isometry3d& T,
                                                          const TablePlane& table, const Images* images, int k,
                                                          bool refines, BoltTest* why) const {
  const Eigen::Isometry3d T_camera_base = T.inverse();
  const double f = calib.focal_px(), cx = calib.left.P(0, 2), cy = calib.left.P(1, 2);
  const cv::Mat left_grey = images ? *images->left_grey : cv::Mat(),
                right_grey = images ? *images->right_grey : cv::Mat();
  const TopFace& coarse_top = candidate.top;
  const Vector3d pc = T_camera_base * coarse_top.centre;
  // The region reaches past the largest head the coarse test let through, so a wider top (a
  // box's) is seen whole and fails the strict test.
  const double gather_m = 0.5 * cfg.bolt_max_head_m * kCoarseSlack + 0.004;
  const double half_px = f * gather_m / pc.z();
  const cv::Point centre_px(static_cast<int>(f * pc.x() / pc.z() + cx), static_cast<int>(f * pc.y() / pc.z() + cy));
  const cv::Rect roi = cv::Rect(centre_px.x - static_cast<int>(half_px), centre_px.y - static_cast<int>(half_px),
                                2 * static_cast<int>(half_px) + 1, 2 * static_cast<int>(half_px) + 1) &
                       cv::Rect(0, 0, left_grey.cols, left_grey.rows);
  Detection det;
  det.class_name = cfg.bolt_class;
  det.p_base = coarse_top.centre;
  det.support = coarse_top.support;
  det.image_box = roi;
  // With images, the full-resolution measurement decides: a candidate it cannot measure at
  // least as well as the coarse grid did is not taken on the coarse grid's word.
  bool accepted = !refines && looks_like_bolt(coarse_top, cfg);
  *why = rejection(coarse_top, "fine",
                   accepted ? "" : "the full resolution measured less of its top than the coarse grid");
  double top_extent_m = coarse_top.extent;
  if (images && k > 1 && roi.area() > 0) {
    const double z_top = pc.z(),
                 z_table = z_top + coarse_top.height / std::max(0.3, std::abs(T.linear().col(2).dot(-table.n)));
    const std::vector<Vector3d> near_top =
        region_points(left_grey, right_grey, T, roi, static_cast<int>(fb() / z_table) - kBandMarginPx,
                      static_cast<int>(fb() / z_top) + kBandMarginPx, [&](const Vector3d& q, int, int) {
                        return std::abs(table.height(q) - coarse_top.height) <= cfg.bolt_shoulder_depth_m &&
                               (table.coords(q) - table.coords(coarse_top.centre)).norm() <= gather_m;
                      });
    const auto fine_top = measure_top_face(near_top, table, cfg);
    if (fine_top && fine_top->support >= coarse_top.support) {
      double fill = -1;
      std::string failure = fine_top_failure(*fine_top, T_camera_base, &fill);
      accepted = failure.empty();
      *why = rejection(*fine_top, "fine", std::move(failure));
      why->fill = fill;
      det.p_base = fine_top->centre;
      det.support = fine_top->support;
      top_extent_m = fine_top->extent;
    }
    // A head that either camera sees only in part is measured off-centre (the matches stop at
    // the image's edge): the part is left to a later frame.
    why->profile = side_profile(candidate.points, det.p_base, table);
    if (accepted && !whole_in_both_images(T_camera_base * det.p_base, 0.5 * top_extent_m)) {
      accepted = false;
      why->stage = "view_edge";
      why->reason = "a camera sees its top only in part";
    }
  }
  return accepted ? std::optional<Detection>(det) : std::nullopt;
}

// The strict shape test on a full-resolution top face. One point per pixel here: a textured flat
// top is nearly full, while a textureless box whose few matches happen to make a head-sized top
// is mostly empty. A top with holes looks narrower than it is, so only a well-filled one is
// compared with its flanks (a ball's cap is dense: 1.0; a far M8 head matched at 0.47 measured
// 1.5 times narrower than its flanks).
std::string PartDetector::Impl::fine_top_failure(const TopFace& top, const Eigen::Isometry3d& T_camera_base,
                                                 double* fill_out) const {
  constexpr double kTopWidthTrustedFill = 0.6;
  const double top_px = calib.focal_px() * top.extent / (T_camera_base * top.centre).z();
  const double fill = top.support / (0.25 * M_PI * top_px * top_px);
  *fill_out = fill;
  if (std::string size = bolt_size_failure(top, cfg); !size.empty()) return size;
  char text[128];
  if (fill < cfg.bolt_min_top_fill) {
    std::snprintf(text, sizeof text, "top fill %.2f < bolt_min_top_fill %.2f", fill, cfg.bolt_min_top_fill);
    return text;
  }
  if (fill < kTopWidthTrustedFill) return {};
  if (widens_below_top(top, cfg)) {
    std::snprintf(text, sizeof text, "shoulder / top width %.2f > bolt_max_shoulder_ratio %.2f",
                  top.shoulder / top.extent, cfg.bolt_max_shoulder_ratio);
    return text;
  }
  if (top.rectangularity > cfg.bolt_max_top_rectangularity) {
    std::snprintf(text, sizeof text, "top rectangularity %.2f > bolt_max_top_rectangularity %.2f", top.rectangularity,
                  cfg.bolt_max_top_rectangularity);
    return text;
  }
  return {};
}

// Above a head on the table: the full-resolution points over it, from just above the head to the
// tallest bolt, within a head's reach of its axis, and the shape test on their top face (the
// shank's end).
std::optional<Detection> PartDetector::Impl::measure_above_head(const Candidate& head, const Eigen::Isometry3d& T,
                                                                const TablePlane& table, const Images& images,
                                                                BoltTest* why) const {
  const Eigen::Isometry3d T_camera_base = T.inverse();
  const Eigen::Vector2d axis = table.coords(head.top.centre);
  *why = rejection(head.top, "above_head", "no shank's end measured above this head on the table");
  const double reach = 0.5 * cfg.bolt_max_head_m;
  std::vector<cv::Point> corners;
  double z_near = std::numeric_limits<double>::infinity(), z_far = 0;
  for (const double h : {head.top.height, cfg.bolt_max_height_m + kBandAboveCut})
    for (const double sx : {-reach, reach})
      for (const double sy : {-reach, reach}) {
        const Vector3d p = T_camera_base * table.point(axis + Eigen::Vector2d(sx, sy), h);
        if (!(p.z() > 0)) return std::nullopt;
        const cv::Point2d px = pixel_of(p);
        corners.emplace_back(static_cast<int>(std::floor(px.x)), static_cast<int>(std::floor(px.y)));
        z_near = std::min(z_near, p.z());
        z_far = std::max(z_far, p.z());
      }
  const cv::Rect roi = cv::boundingRect(corners) & cv::Rect(0, 0, images.left_grey->cols, images.left_grey->rows);
  if (roi.area() <= 0) return std::nullopt;
  constexpr double kAboveHeadM = 0.006;
  const std::vector<Vector3d> above =
      region_points(*images.left_grey, *images.right_grey, T, roi, static_cast<int>(fb() / z_far) - kBandMarginPx,
                    static_cast<int>(fb() / z_near) + 1 + kBandMarginPx, [&](const Vector3d& q, int, int) {
                      const double h = table.height(q);
                      return h > head.top.height + kAboveHeadM && h <= cfg.bolt_max_height_m &&
                             (table.coords(q) - axis).norm() <= reach;
                    });
  constexpr std::size_t kMinPoints = 30;
  if (above.size() < kMinPoints) return std::nullopt;
  const auto top = measure_top_face(above, table, cfg);
  if (!top) return std::nullopt;
  double fill = -1;
  if (std::string failure = fine_top_failure(*top, T_camera_base, &fill); !failure.empty()) {
    *why = rejection(*top, "above_head", std::move(failure));
    why->fill = fill;
    return std::nullopt;
  }
  *why = rejection(*top, "view_edge", "a camera sees its top only in part");
  why->fill = fill;
  if (!whole_in_both_images(T_camera_base * top->centre, 0.5 * top->extent)) return std::nullopt;
  Detection det;
  det.class_name = cfg.bolt_class;
  det.p_base = top->centre;
  det.support = top->support;
  det.image_box = roi;
  return det;
}

// CAD registration of the bolts, when the task gives a model: ICP from the model standing upright
// (its z along the table normal) with its top on the measured top.
void PartDetector::Impl::register_bolts(const std::vector<Candidate>& bolts, const TablePlane& table,
                                        FrameResult& out) const {
  const auto model = cad.find(cfg.bolt_class);
  if (model == cad.end()) return;
  for (Detection& det : out.detections) {
    if (det.class_name != cfg.bolt_class) continue;
    const Candidate* source = nullptr;
    for (const Candidate& c : bolts) {
      if (!source || (c.top.centre - det.p_base).norm() < (source->top.centre - det.p_base).norm()) source = &c;
    }
    if (!source) continue;
    Eigen::Isometry3d guess = Eigen::Isometry3d::Identity();
    guess.linear() = Eigen::Quaterniond::FromTwoVectors(Vector3d::UnitZ(), table.n).toRotationMatrix();
    guess.translation() = det.p_base - model->second.height_m * table.n;
    std::vector<Eigen::Vector3f> scene;
    for (const Vector3d& q : source->points) scene.push_back(q.cast<float>());
    if (const auto m = model->second.matcher->match(scene, guess)) {
      det.T_base_part = m->T_scene_model;
      det.mesh = model->second.mesh;
      det.registered = true;
      det.cad_rmse_m = m->rmse_m;
      det.cad_inlier_ratio = m->inlier_ratio;
    }
  }
}
}  // namespace vfix::perception
