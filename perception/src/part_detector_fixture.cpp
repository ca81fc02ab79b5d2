// The colour-marked fixture: its footprint from the colour blob's outline, its top's height
// measured twice and weighed against the task's, and its pose (see part_detector_impl.hpp).
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "part_detector_impl.hpp"

namespace vfix::perception {

// The colour-marked fixture from the colour search's blob: its footprint is where the blob's rays
// meet both the plane of its top and the table (see colour_blob.hpp). Returns the blob's mask,
// grown, whose pixels the clusters leave out (empty without a blob).
cv::Mat PartDetector::Impl::add_fixture(const ColourSearch& colour, const Eigen::Isometry3d& T, const TablePlane& table,
                                        const Images* images, int k, FrameResult& out) const {
  cv::Mat fixture_mask;
  if (!colour.blob) return fixture_mask;
  cv::dilate(colour.blob->mask, fixture_mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(15, 15)));
  const std::optional<double> height = fixture_top_height(*colour.blob, T, table, images, k, out.disparity_band_px);
  if (!height) return fixture_mask;
  if (auto det = fixture_from_blob(*colour.blob, fixture_mask, T, table, *height))
    out.detections.push_back(std::move(*det));
  return fixture_mask;
}

// The colour-marked part seen as `blob`: the footprint (the rays of its outline meet the plane
// of its top and the table in two regions that overlap exactly in it), its centroid lifted to
// the top, and the pose of the known rectangle that fits it (x along the long side, on the
// table). A blob the view cuts off is completed from the known size when its outline fixes it.
std::optional<Detection> PartDetector::Impl::fixture_from_blob(const ColourBlob& blob, const cv::Mat& grown_mask,
                                                               const Eigen::Isometry3d& T, const TablePlane& table,
                                                               double height_m) const {
  std::vector<cv::Point2f> on_top, on_table;
  for (const cv::Point& px : blob.hull) {
    Vector3d o, dir;
    pixel_ray(T, px.x, px.y, &o, &dir);
    const auto top = table.intersect(o, dir, height_m), bottom = table.intersect(o, dir, 0.0);
    if (!top || !bottom) continue;
    // Plane coordinates in millimetres keep OpenCV's float geometry well conditioned.
    const Eigen::Vector2d a = 1000.0 * table.coords(*top), b = 1000.0 * table.coords(*bottom);
    on_top.emplace_back(static_cast<float>(a.x()), static_cast<float>(a.y()));
    on_table.emplace_back(static_cast<float>(b.x()), static_cast<float>(b.y()));
  }
  if (on_top.size() < 3) return std::nullopt;
  std::vector<cv::Point2f> hull_top, hull_table, footprint;
  cv::convexHull(on_top, hull_top);
  cv::convexHull(on_table, hull_table);
  cv::intersectConvexConvex(hull_top, hull_table, footprint, true);
  const cv::Moments m = footprint.size() >= 3 ? cv::moments(footprint) : cv::Moments();
  if (!(m.m00 > 0)) return std::nullopt;

  const bool cut =
      blob.touches_border || (!self_mask_grown.empty() && cv::countNonZero(self_mask_grown & grown_mask) > 0);
  const Eigen::Isometry3d T_camera_base = T.inverse();
  std::vector<FootprintEdge> edges;
  for (std::size_t i = 0; i < footprint.size(); ++i) {
    const cv::Point2f& a = footprint[i];
    const cv::Point2f& b = footprint[(i + 1) % footprint.size()];
    FootprintEdge e{Eigen::Vector2d(a.x, a.y) / 1000.0, Eigen::Vector2d(b.x, b.y) / 1000.0, true};
    if (cut) {  // an edge the view's border draws, at the top's height or the table's, is no outline
      const Eigen::Vector2d mid = 0.5 * (e.a + e.b);
      e.silhouette = !at_edge_of_view(pixel_of(T_camera_base * table.point(mid, height_m))) &&
                     !at_edge_of_view(pixel_of(T_camera_base * table.point(mid, 0.0)));
    }
    edges.push_back(e);
  }
  constexpr double kSizeToleranceM = 0.004;
  std::optional<Rectangle2d> rectangle;
  if (cfg.fixture_length_m) {
    rectangle = fit_known_rectangle(edges, *cfg.fixture_length_m, *cfg.fixture_width_m, kSizeToleranceM);
  } else if (!cut) {  // no size stated: the whole footprint's own rectangle gives the long side
    const cv::RotatedRect r = cv::minAreaRect(footprint);
    const double long_side_deg = r.size.width >= r.size.height ? r.angle : r.angle + 90.0;
    rectangle = Rectangle2d{Eigen::Vector2d(r.center.x, r.center.y) / 1000.0,
                            std::remainder(long_side_deg * M_PI / 180.0, M_PI)};
  }
  if (cut && !rectangle) return std::nullopt;  // part of it out of view, and its outline does not say where
  const Eigen::Vector2d centre = cut ? rectangle->centre : Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00) / 1000.0;

  Detection det;
  det.class_name = cfg.fixture_class;
  det.p_base = table.point(centre, height_m);
  if (rectangle) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear().col(0) = std::cos(rectangle->yaw) * table.e1 + std::sin(rectangle->yaw) * table.e2;
    pose.linear().col(2) = table.n;
    pose.linear().col(1) = table.n.cross(pose.linear().col(0));
    pose.translation() = table.point(centre, 0.0);
    det.T_base_part = pose;
    if (const auto model = cad.find(cfg.fixture_class); model != cad.end()) det.mesh = model->second.mesh;
  }
  det.image_box = blob.box;
  det.image_oriented_box = blob.oriented_box;
  det.support = blob.area_px;
  return det;
}

// The height of the fixture's top, measured twice: from its outline's top edges matched in both
// images, and by stereo inside its blob (see top_height_inside). Each fails its own way and both
// then read low: the outline's densest slab can be its vertical edges, and stereo on a shiny top
// matches what the top mirrors, below the surface. So where the two differ the higher stands.
// The task's height is the prior: it stands when either measurement confirms it (within what
// stereo resolves); otherwise a measurement beyond the tolerance from it (stereo saw something
// else) is set aside and what is left replaces it. None when the task states none and stereo
// cannot tell.
std::optional<double> PartDetector::Impl::fixture_top_height(const ColourBlob& blob, const Eigen::Isometry3d& T,
                                                             const TablePlane& table, const Images* images, int k,
                                                             const cv::Vec2i& band) const {
  std::optional<double> outline = images ? top_height_of_outline(blob, T, table, *images, band) : std::nullopt;
  std::optional<double> inside = top_height_inside(blob.mask, T, table, images, k);
  if (const std::optional<double> stated = cfg.fixture_height_m) {
    const auto gap = [&](const std::optional<double>& h) { return h ? std::abs(*h - *stated) : HUGE_VAL; };
    if (gap(outline) <= cfg.fixture_height_resolution_m || gap(inside) <= cfg.fixture_height_resolution_m)
      return stated;
    if (gap(outline) > cfg.fixture_height_tolerance_m) outline.reset();
    if (gap(inside) > cfg.fixture_height_tolerance_m) inside.reset();
    if (!outline && !inside) return stated;
  }
  constexpr double kAgreementM = 0.002;
  if (outline && inside)  // agreeing, the outline's is the more precise
    return std::abs(*outline - *inside) <= kAgreementM ? *outline : std::max(*outline, *inside);
  return outline ? outline : inside;
}

// The height of the fixture's top edges: the densest slab of its outline's matches (see
// match_outline). The top's edges gather at one height, the vertical edges spread from the foot
// up, and a highlight that moves the colour's edge in one image errs either way.
std::optional<double> PartDetector::Impl::top_height_of_outline(const ColourBlob& blob, const Eigen::Isometry3d& T,
                                                                const TablePlane& table, const Images& images,
                                                                const cv::Vec2i& band) const {
  if (!images.right_rect) return std::nullopt;
  std::vector<double> heights;
  for (const OutlineMatch& m :
       match_outline(blob, *images.left_rect, *images.right_rect, band[0], band[0] + band[1], cfg)) {
    const double h = table.height(point(T, m.u, m.v, m.disparity));
    if (h > cfg.cut_min_m && h <= cfg.cut_max_m) heights.push_back(h);
  }
  constexpr double kSlabM = 0.003, kMinShare = 0.15;
  constexpr int kMinPoints = 20;
  const auto top = densest_slab(std::move(heights), kSlabM, kMinPoints, kMinShare);
  return top ? std::optional<double>(top->height_m) : std::nullopt;
}

// What stereo measures of the fixture's top inside its blob (see fixture_top_height).
std::optional<double> PartDetector::Impl::top_height_inside(const cv::Mat& blob_mask, const Eigen::Isometry3d& T,
                                                            const TablePlane& table, const Images* images,
                                                            int k) const {
  cv::Mat inside;
  cv::erode(blob_mask, inside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(9, 9)));
  const Eigen::Isometry3d T_camera_base = T.inverse();
  const auto& cloud = last_cloud;
  std::vector<double> heights;
  std::vector<double> depths;  // along the optical axis, of the same points
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const int v = static_cast<int>(full_resolution_pixel(k, static_cast<int>(r)));
    if (v >= inside.rows) break;
    const uchar* row = inside.ptr<uchar>(v);
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const int u = static_cast<int>(full_resolution_pixel(k, static_cast<int>(c)));
      if (u >= inside.cols) break;
      const auto& p = cloud.points[r * cloud.width + c];
      if (!row[u] || !std::isfinite(p.x)) continue;
      const Vector3d q(p.x, p.y, p.z);
      const double h = table.height(q);
      if (h <= cfg.cut_min_m || h > cfg.cut_max_m) continue;
      heights.push_back(h);
      depths.push_back((T_camera_base * q).z());
    }
  }
  // The coarse grid's heights spread by a few millimetres at the far end of the depth range.
  constexpr double kCoarseSlabM = 0.006, kFineSlabM = 0.002;
  constexpr int kMinCoarsePoints = 30, kMinFinePoints = 200;
  constexpr double kMinCoarseShare = 0.2, kMinFineShare = 0.3;
  const std::optional<Slab> coarse = top_slab(heights, kCoarseSlabM, kMinCoarsePoints, kMinCoarseShare);
  std::optional<double> measured;
  if (coarse) measured = coarse->height_m;
  if (coarse && images && k > 1) {
    double d_lo = std::numeric_limits<double>::infinity(), d_hi = 0;
    for (std::size_t i = 0; i < heights.size(); ++i)
      if (std::abs(heights[i] - coarse->height_m) <= kCoarseSlabM) {
        d_lo = std::min(d_lo, fb() / depths[i]);
        d_hi = std::max(d_hi, fb() / depths[i]);
      }
    const cv::Rect roi = cv::boundingRect(inside);
    std::vector<double> fine_heights;
    region_points(*images->left_grey, *images->right_grey, T, roi, static_cast<int>(d_lo) - kBandMarginPx,
                  static_cast<int>(d_hi) + 1 + kBandMarginPx, [&](const Vector3d& q, int u, int v) {
                    const double h = table.height(q);
                    if (inside.at<uchar>(v, u) && std::abs(h - coarse->height_m) <= kCoarseSlabM)
                      fine_heights.push_back(h);
                    return false;
                  });
    if (const auto top = top_slab(std::move(fine_heights), kFineSlabM, kMinFinePoints, kMinFineShare))
      measured = top->height_m;
  }
  return measured;
}

}  // namespace vfix::perception
