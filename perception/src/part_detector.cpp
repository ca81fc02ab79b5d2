// The per-frame pipeline. The only translation unit of perception that includes PCL's
// segmentation headers: keep it that way (they cost seconds to compile).
#include "vfix/perception/part_detector.hpp"

#include <pcl/console/print.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <future>
#include <map>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <stdexcept>

#include "colour_blob.hpp"
#include "geometry.hpp"
#include "vfix/perception/cad_matcher.hpp"
#include "vfix/perception/disparity.hpp"
#include "vfix/perception/stereo_rectifier.hpp"

namespace vfix::perception {

using Eigen::Vector3d;
using Eigen::Vector3f;

namespace {

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(now - last_).count();
    last_ = now;
    return ms;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

cv::Mat grey(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat g;
  cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
  return g;
}

int round_up_16(int v) { return std::max(16, (v + 15) / 16 * 16); }

// The full-resolution pixel coordinate at the centre of cell i of a grid reduced by k.
double full_resolution_pixel(int k, int i) { return k * i + 0.5 * (k - 1); }

pcl::PointCloud<pcl::PointXYZ>::Ptr voxelized(const pcl::PointCloud<pcl::PointXYZ>::Ptr& cloud, double leaf_m) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr out(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(cloud);
  const float leaf = static_cast<float>(leaf_m);
  grid.setLeafSize(leaf, leaf, leaf);
  grid.filter(*out);
  return out;
}

}  // namespace

struct PartDetector::Impl {
  StereoCalibration calib;
  DetectorConfig cfg;
  StereoRectifier rectifier;
  DisparityConfig full_band;                  // full resolution, from the configured depth range
  std::optional<DisparityMatcher> coarse;     // at 1 / coarse_scale of the resolution
  std::optional<Eigen::Vector4d> last_table;  // base frame, from the previous frame
  pcl::PointCloud<pcl::PointXYZRGB> last_cloud;
  cv::Mat self_mask;        // full resolution, 255 where the self filter's box hides the scene (empty: none)
  cv::Mat self_mask_grown;  // the same, grown by a few pixels: where a part's outline may be the mask's

  static constexpr double kBandBelowTable = 0.02, kBandAboveCut = 0.01;
  static constexpr int kBandMarginPx = 6;
  static constexpr double kCoarseSlack = 1.4;
  // A hex head is at most this tall (M16: 10 mm), measured on the coarse grid [m].
  static constexpr double kMaxHeadHeightM = 0.015;

  // The colour blob needs only the left image: it is searched for on a second thread while this
  // one builds the cloud and fits the table (each stage is single-threaded).
  struct ColourSearch {
    std::optional<ColourBlob> blob;
    cv::Mat colour_half;  // every pixel of the task's colour, at half resolution
    double ms = 0;
  };
  struct Images {
    const cv::Mat* left_rect;
    const cv::Mat* right_rect;
    const cv::Mat* left_grey;
    const cv::Mat* right_grey;
    std::future<ColourSearch>* colour;
  };
  // Plane, fixture, height cut, clusters, bolts, refinement and CAD on last_cloud, whose grid is
  // 1/k of the full-resolution image; without images there is no colour and no refinement.
  void analyse(const Eigen::Isometry3d& T, bool have_pose, int k, const Images* images, Stopwatch& clock,
               FrameResult& out);

  // A cluster that passed the coarse bolt test.
  struct Candidate {
    TopFace top;
    std::vector<Vector3d> points;  // the cluster's (coarse) points, for CAD registration
    // A head on the table with no candidate above it: a bolt standing on its head whose bare
    // shank the coarse grid matched too little of; the full resolution looks above it.
    bool head_on_table = false;
  };
  // The stages of analyse(), in order.
  std::optional<Eigen::Vector4d> fit_table(const Eigen::Isometry3d& T, bool have_pose, int k) const;
  cv::Mat add_fixture(const ColourSearch& colour, const Eigen::Isometry3d& T, const TablePlane& table,
                      const Images* images, int k, FrameResult& out) const;
  std::optional<double> fixture_top_height(const ColourBlob& blob, const Eigen::Isometry3d& T, const TablePlane& table,
                                           const Images* images, int k, const cv::Vec2i& band) const;
  std::optional<double> top_height_of_outline(const ColourBlob& blob, const Eigen::Isometry3d& T,
                                              const TablePlane& table, const Images& images,
                                              const cv::Vec2i& band) const;
  std::optional<double> top_height_inside(const cv::Mat& blob_mask, const Eigen::Isometry3d& T, const TablePlane& table,
                                          const Images* images, int k) const;
  pcl::PointCloud<pcl::PointXYZ>::Ptr height_cut(const TablePlane& table, int k, const cv::Mat& fixture_mask,
                                                 const cv::Mat& colour_half, FrameResult& out) const;
  std::vector<Candidate> bolt_candidates(const pcl::PointCloud<pcl::PointXYZ>::Ptr& voxels, const TablePlane& table,
                                         bool refines, std::vector<BoltTest>& tests) const;
  // Empty when the full-resolution top is a bolt's; else the check it fails. Sets *fill.
  std::string fine_top_failure(const TopFace& top, const Eigen::Isometry3d& T_camera_base, double* fill) const;
  std::optional<Detection> measure_above_head(const Candidate& head, const Eigen::Isometry3d& T,
                                              const TablePlane& table, const Images& images, BoltTest* why) const;
  std::optional<Detection> measure_bolt(const Candidate& candidate, const Eigen::Isometry3d& T, const TablePlane& table,
                                        const Images* images, int k, bool refines, BoltTest* why) const;
  void register_bolts(const std::vector<Candidate>& bolts, const TablePlane& table, FrameResult& out) const;

  struct CadEntry {
    std::shared_ptr<const constraints::TriangleMesh> mesh;
    std::unique_ptr<CadMatcher> matcher;
    double height_m = 0;  // of the model above its z = 0
  };
  std::map<std::string, CadEntry> cad;

  Impl(const StereoCalibration& c, const DetectorConfig& config) : calib(c), cfg(config), rectifier(c) {
    cfg.validate();
    // RANSAC on a sparse strided cloud meets collinear samples now and then, and PCL 1.13 reports
    // each at its error level: noise on the console, not news. Every PCL call here is checked by
    // its result instead (the plane's coefficients and inliers, the cloud writer's status).
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    for (const auto& [cls, model] : cfg.cad_models) {
      CadEntry e;
      e.mesh =
          std::make_shared<const constraints::TriangleMesh>(constraints::load_triangle_mesh(model.file, model.scale));
      CadMatchConfig m;
      m.voxel_m = 0.002;
      m.normal_radius_m = 0.005;
      m.feature_radius_m = 0.01;
      m.icp_max_distance_m = 0.004;
      m.upright = true;  // parts stand on the table; a partial view must not tilt them
      e.matcher = std::make_unique<CadMatcher>(sample_surface(*e.mesh, 0.001), m);
      e.height_m = e.mesh->max_corner().z();
      cad.emplace(cls, std::move(e));
    }
    if (cfg.has_self_filter()) {
      self_mask = self_filter_mask();
      cv::dilate(self_mask, self_mask_grown, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(9, 9)));
    }
    const double fb = c.focal_px() * c.baseline_m();
    full_band = cfg.disparity;
    full_band.min_disparity = std::max(0, static_cast<int>(std::floor(fb / cfg.max_depth_m)));
    const double needed = std::ceil(fb / cfg.min_depth_m) - full_band.min_disparity;
    if (!(needed <= kMaxDisparities)) {
      throw std::invalid_argument(
          "perception.min_depth_m " + std::to_string(cfg.min_depth_m) + " m with this calibration (focal x baseline " +
          std::to_string(fb) + " px m) needs " + std::to_string(static_cast<long long>(needed)) +
          " disparities; at most " + std::to_string(kMaxDisparities) +
          ": min_depth_m >= " + std::to_string(fb / (kMaxDisparities + full_band.min_disparity)) + " m");
    }
    full_band.num_disparities = round_up_16(static_cast<int>(needed));
  }

  double fb() const { return calib.focal_px() * calib.baseline_m(); }

  // The self filter's box is fixed in the camera frame, so its image is a fixed region: the
  // convex hull of its projected corners (corners behind the camera are pulled in front of it).
  cv::Mat self_filter_mask() const {
    const double f = calib.focal_px(), cx = calib.left.P(0, 2), cy = calib.left.P(1, 2);
    std::vector<cv::Point> corners;
    for (int i = 0; i < 8; ++i) {
      const Vector3d lo = cfg.self_filter_min_camera_m, hi = cfg.self_filter_max_camera_m;
      const Vector3d p((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), std::max(0.01, (i & 4) ? hi.z() : lo.z()));
      corners.emplace_back(cvRound(f * p.x() / p.z() + cx), cvRound(f * p.y() / p.z() + cy));
    }
    std::vector<cv::Point> hull;
    cv::convexHull(corners, hull);
    cv::Mat mask = cv::Mat::zeros(calib.left.image_size, CV_8U);
    cv::fillConvexPoly(mask, hull, cv::Scalar(255));
    return mask;
  }

  // The rectified left image's pixel of a point in the left optical frame (z > 0).
  cv::Point2d pixel_of(const Vector3d& p_camera) const {
    const double f = calib.focal_px();
    return {f * p_camera.x() / p_camera.z() + calib.left.P(0, 2), f * p_camera.y() / p_camera.z() + calib.left.P(1, 2)};
  }

  bool expects_to_see(const Vector3d& p_base, const Eigen::Isometry3d& T, double radius_m) const {
    const Vector3d p = T.inverse() * p_base;
    if (!(p.z() >= cfg.min_depth_m && p.z() <= cfg.max_depth_m)) return false;
    const double f = calib.focal_px();
    const cv::Point2d px = pixel_of(p);
    const int u = static_cast<int>(std::lround(px.x)), v = static_cast<int>(std::lround(px.y));
    const int radius_px = static_cast<int>(std::ceil(f * radius_m / p.z())), margin = 20 + radius_px;
    const cv::Size size = calib.left.image_size;
    if (u < margin || v < margin || u >= size.width - margin || v >= size.height - margin) return false;
    // The right camera must see it whole too: the detector drops a head that either camera sees
    // only in part, so such a part's absence is no miss.
    if (u - fb() / p.z() < margin) return false;
    if (self_mask.empty()) return true;
    // Clear of the self filter: the part's square around its centre holds no masked pixel.
    const cv::Rect part(u - radius_px, v - radius_px, 2 * radius_px + 1, 2 * radius_px + 1);
    return cv::countNonZero(self_mask(part)) == 0;
  }

  // Ray through full-resolution pixel (u, v) of the rectified left image, in the base frame.
  void pixel_ray(const Eigen::Isometry3d& T, double u, double v, Vector3d* origin, Vector3d* dir) const {
    const double f = calib.focal_px(), cx = calib.left.P(0, 2), cy = calib.left.P(1, 2);
    *origin = T.translation();
    *dir = (T.linear() * Vector3d((u - cx) / f, (v - cy) / f, 1.0)).normalized();
  }

  // The point seen at full-resolution pixel (u, v) with full-resolution disparity disp.
  Vector3d point(const Eigen::Isometry3d& T, double u, double v, double disp) const {
    const double f = calib.focal_px(), z = fb() / disp;
    return T * Vector3d((u - calib.left.P(0, 2)) / f * z, (v - calib.left.P(1, 2)) / f * z, z);
  }

  // The disparity band [lo, hi] (full resolution) of the work volume: heights from just below the
  // table to above the cut, as a grid of this frame's pixel rays sees them between those planes.
  // The full configured band before a table is known.
  cv::Vec2i work_volume_band(const Eigen::Isometry3d& T) const {
    const cv::Vec2i full(full_band.min_disparity, full_band.min_disparity + full_band.num_disparities);
    if (!last_table) return full;
    const TablePlane table(*last_table);
    double lo = 1e9, hi = 0;
    const int w = calib.left.image_size.width, h = calib.left.image_size.height;
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 8; ++j) {
        Vector3d o, dir;
        pixel_ray(T, (w - 1) * i / 8.0, (h - 1) * j / 8.0, &o, &dir);
        for (const double height : {-kBandBelowTable, cfg.cut_max_m + kBandAboveCut}) {
          const auto q = table.intersect(o, dir, height);
          if (!q) return full;  // a ray that misses the table: keep the whole band
          const double depth = (*q - o).dot(T.linear().col(2));
          lo = std::min(lo, fb() / depth);
          hi = std::max(hi, fb() / depth);
        }
      }
    return {std::max(full[0], static_cast<int>(std::floor(lo)) - kBandMarginPx),
            std::min(full[1], static_cast<int>(std::ceil(hi)) + kBandMarginPx)};
  }

  // Full-resolution disparity of a region of the left image over a band [lo, hi]. The right crop
  // is shifted left by lo, so the matcher searches 0..hi-lo and needs only that much extra width
  // (OpenCV leaves the first num_disparities columns of its input without a value).
  cv::Mat region_disparity(const cv::Mat& left_grey, const cv::Mat& right_grey, const cv::Rect& roi, int lo,
                           int hi) const {
    DisparityConfig c = cfg.disparity;
    c.min_disparity = 0;
    c.num_disparities = round_up_16(hi - std::max(0, lo));
    c.pad_left_border = false;
    const int shift = std::max(0, lo);
    cv::Mat out(roi.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
    const int x0 = std::max(shift, roi.x - c.num_disparities);  // the right crop starts at x0 - shift >= 0
    if (x0 >= roi.br().x) return out;  // every match of this region lies left of the right image
    const cv::Rect left_crop(x0, roi.y, roi.br().x - x0, roi.height);
    const cv::Rect right_crop(x0 - shift, roi.y, left_crop.width, roi.height);
    DisparityMatcher matcher(c);
    cv::Mat d = matcher.compute(left_grey(left_crop), right_grey(right_crop));
    d += static_cast<float>(shift);         // NaN stays NaN
    const int first = std::max(roi.x, x0);  // image column of the first region column computed
    d.colRange(first - x0, d.cols).copyTo(out.colRange(first - roi.x, out.cols));
    return out;
  }

  // The base-frame points of a region's full-resolution disparity over [lo, hi] that
  // keep(point, u, v) accepts (u, v: the left image's pixel).
  template <class Keep>
  std::vector<Vector3d> region_points(const cv::Mat& left_grey, const cv::Mat& right_grey, const Eigen::Isometry3d& T,
                                      const cv::Rect& roi, int lo, int hi, Keep&& keep) const {
    const cv::Mat fine = region_disparity(left_grey, right_grey, roi, lo, hi);
    std::vector<Vector3d> out;
    for (int y = 0; y < fine.rows; ++y) {
      const float* d = fine.ptr<float>(y);
      for (int x = 0; x < fine.cols; ++x) {
        if (!(d[x] > 0)) continue;
        const Vector3d q = point(T, roi.x + x, roi.y + y, d[x]);
        if (keep(q, roi.x + x, roi.y + y)) out.push_back(q);
      }
    }
    return out;
  }

  // Whether a disk of this radius around p_camera lies inside both rectified images.
  bool whole_in_both_images(const Vector3d& p_camera, double radius_m) const {
    if (!(p_camera.z() > 0)) return false;
    const double r = calib.focal_px() * radius_m / p_camera.z(), disparity = fb() / p_camera.z();
    const cv::Point2d px = pixel_of(p_camera);
    const cv::Size size = calib.left.image_size;
    return px.x - disparity - r >= 0 && px.x + r <= size.width - 1 && px.y - r >= 0 && px.y + r <= size.height - 1;
  }

  // Whether the image there is the edge of what the camera sees of the scene: near the image's
  // border or the self filter's region.
  bool at_edge_of_view(const cv::Point2d& px) const {
    constexpr double kMarginPx = 4;
    const cv::Size size = calib.left.image_size;
    if (!(px.x >= kMarginPx && px.y >= kMarginPx && px.x < size.width - kMarginPx && px.y < size.height - kMarginPx))
      return true;
    return !self_mask_grown.empty() && self_mask_grown.at<uchar>(cvRound(px.y), cvRound(px.x));
  }

  // The colour-marked part seen as `blob`: the footprint (the rays of its outline meet the plane
  // of its top and the table in two regions that overlap exactly in it), its centroid lifted to
  // the top, and the pose of the known rectangle that fits it (x along the long side, on the
  // table). A blob the view cuts off is completed from the known size when its outline fixes it.
  std::optional<Detection> fixture_from_blob(const ColourBlob& blob, const cv::Mat& grown_mask,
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
};

PartDetector::PartDetector(const StereoCalibration& calibration, const DetectorConfig& config)
    : impl_(std::make_unique<Impl>(calibration, config)) {}
PartDetector::~PartDetector() = default;
const DetectorConfig& PartDetector::config() const { return impl_->cfg; }
bool PartDetector::expects_to_see(const Eigen::Vector3d& p_base, const Eigen::Isometry3d& T_base_camera,
                                  double radius_m) const {
  return impl_->expects_to_see(p_base, T_base_camera, radius_m);
}

FrameResult PartDetector::detect(const cv::Mat& left_raw, const cv::Mat& right_raw,
                                 const std::optional<Eigen::Isometry3d>& pose) {
  Impl& s = *impl_;
  const DetectorConfig& cfg = s.cfg;
  const Eigen::Isometry3d T = pose.value_or(Eigen::Isometry3d::Identity());
  const auto start = std::chrono::steady_clock::now();
  FrameResult out;
  Stopwatch clock;

  cv::Mat right_rect;
  s.rectifier.rectify(left_raw, right_raw, &out.left_rect, &right_rect);
  const cv::Mat left_grey = grey(out.left_rect), right_grey = grey(right_rect);
  out.times.rectify_ms = clock.lap();

  // Coarse disparity: a reduced image over the work volume's band.
  const int k = cfg.coarse_scale;
  const cv::Vec2i band = s.work_volume_band(T);
  out.disparity_band_px = {band[0], band[1] - band[0]};
  {
    DisparityConfig c = cfg.disparity;
    // The speckle filter's window is an area in full-resolution pixels: at 1/k of the resolution
    // it covers k^2 times less. Unscaled, a far bolt head (10 px across at half size, 2-3 px of
    // disparity above the table) was removed as a speckle.
    c.speckle_window = cfg.disparity.speckle_window / (k * k);
    c.min_disparity = band[0] / k;
    const int needed_span = (band[1] + k - 1) / k - c.min_disparity;
    c.num_disparities = round_up_16(needed_span);
    // Keep the matcher (and its buffers: a new one costs a reallocation) while its band covers
    // the one wanted; replace it when it does not, or when it is far too wide (after the first
    // frame's full band). A new band gets 4 px of room (8 at full resolution) on each side.
    const int need_lo = c.min_disparity, need_hi = c.min_disparity + needed_span;
    const bool covers = s.coarse && s.coarse->config().min_disparity <= need_lo &&
                        s.coarse->config().min_disparity + s.coarse->config().num_disparities >= need_hi &&
                        s.coarse->config().num_disparities <= 2 * needed_span + 32;
    if (!covers) {
      c.min_disparity = std::max(0, need_lo - 4);
      c.num_disparities = round_up_16(need_hi + 4 - c.min_disparity);
      s.coarse.emplace(c);
    }
  }
  cv::Mat small_left = left_grey, small_right = right_grey;
  if (k > 1) {
    cv::resize(left_grey, small_left, cv::Size(), 1.0 / k, 1.0 / k, cv::INTER_AREA);
    cv::resize(right_grey, small_right, cv::Size(), 1.0 / k, 1.0 / k, cv::INTER_AREA);
  }
  const cv::Mat coarse = s.coarse->compute(small_left, small_right);
  out.disparity = coarse * static_cast<double>(k);  // in full-resolution pixels, on the reduced grid
  out.times.disparity_ms = clock.lap();
  std::future<Impl::ColourSearch> colour_search = std::async(std::launch::async, [&left = out.left_rect, &cfg] {
    Impl::ColourSearch c;
    Stopwatch w;
    c.blob = find_colour_blob(left, cfg, &c.colour_half);
    c.ms = w.lap();
    return c;
  });

  // Organized cloud in the base frame: one point per reduced pixel, at the full-resolution pixel
  // it covers the centre of.
  auto full_pixel = [k](int i) { return full_resolution_pixel(k, i); };
  auto& cloud = s.last_cloud;
  cloud.width = static_cast<std::uint32_t>(out.disparity.cols);
  cloud.height = static_cast<std::uint32_t>(out.disparity.rows);
  cloud.is_dense = false;
  cloud.points.resize(static_cast<std::size_t>(cloud.width) * cloud.height);
  const bool colour = out.left_rect.channels() == 3;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const float* drow = out.disparity.ptr<float>(static_cast<int>(r));
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      pcl::PointXYZRGB& p = cloud.points[r * cloud.width + c];
      const float d = drow[c];
      const bool hidden =
          !s.self_mask.empty() && s.self_mask.at<uchar>(static_cast<int>(full_pixel(static_cast<int>(r))),
                                                        static_cast<int>(full_pixel(static_cast<int>(c))));
      if (!(d > 0.0f) || hidden) {
        p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const double u = full_pixel(static_cast<int>(c)), v = full_pixel(static_cast<int>(r));
      const Eigen::Vector3f pb = s.point(T, u, v, d).cast<float>();
      p.x = pb.x();
      p.y = pb.y();
      p.z = pb.z();
      const int ui = std::min(out.left_rect.cols - 1, static_cast<int>(u)),
                vi = std::min(out.left_rect.rows - 1, static_cast<int>(v));
      if (colour) {
        const cv::Vec3b bgr = out.left_rect.at<cv::Vec3b>(vi, ui);
        p.b = bgr[0];
        p.g = bgr[1];
        p.r = bgr[2];
      } else {
        p.r = p.g = p.b = out.left_rect.at<uchar>(vi, ui);
      }
    }
  }
  out.times.cloud_ms = clock.lap();

  const Impl::Images images{&out.left_rect, &right_rect, &left_grey, &right_grey, &colour_search};
  s.analyse(T, pose.has_value(), k, &images, clock, out);
  out.times.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

FrameResult PartDetector::detect_in_cloud(const OrganizedCloud& input, const std::optional<Eigen::Isometry3d>& pose) {
  Impl& s = *impl_;
  if (input.width <= 0 || input.height <= 0 ||
      input.points_base.size() != static_cast<std::size_t>(input.width) * input.height) {
    throw std::invalid_argument("detect_in_cloud: points_base must hold width * height points");
  }
  const auto start = std::chrono::steady_clock::now();
  FrameResult out;
  Stopwatch clock;
  auto& cloud = s.last_cloud;
  cloud.width = static_cast<std::uint32_t>(input.width);
  cloud.height = static_cast<std::uint32_t>(input.height);
  cloud.is_dense = false;
  cloud.points.resize(input.points_base.size());
  for (std::size_t i = 0; i < input.points_base.size(); ++i) {
    const Eigen::Vector3f& p = input.points_base[i];
    cloud.points[i].x = p.x();
    cloud.points[i].y = p.y();
    cloud.points[i].z = p.z();
    cloud.points[i].r = cloud.points[i].g = cloud.points[i].b = 128;
  }
  out.times.cloud_ms = clock.lap();
  s.analyse(pose.value_or(Eigen::Isometry3d::Identity()), pose.has_value(), 1, nullptr, clock, out);
  out.times.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void PartDetector::Impl::analyse(const Eigen::Isometry3d& T, bool have_pose, int k, const Images* images,
                                 Stopwatch& clock, FrameResult& out) {
  const bool refines = images != nullptr && k > 1;  // the coarse test may be looser: the fine one decides
  if (const auto plane = fit_table(T, have_pose, k)) {
    out.table_plane_base = *plane;
    out.table_found = true;
  }
  out.times.plane_ms = clock.lap();
  ColourSearch colour;
  if (images) {
    colour = images->colour->get();
    clock.lap();  // waiting for it is in neither stage (the frame's wall time has it)
  }
  if (!out.table_found) {
    last_table.reset();
    return;
  }
  last_table = out.table_plane_base;
  const TablePlane table(out.table_plane_base);

  // The colour-marked fixture, first: its pixels are kept out of the clusters.
  const cv::Mat fixture_mask = add_fixture(colour, T, table, images, k, out);
  out.times.colour_ms = colour.ms + clock.lap();

  const pcl::PointCloud<pcl::PointXYZ>::Ptr voxels = height_cut(table, k, fixture_mask, colour.colour_half, out);
  out.times.cut_ms = clock.lap();

  const std::vector<Candidate> bolts = bolt_candidates(voxels, table, refines, out.bolt_tests);
  out.times.clusters_ms = clock.lap();

  // The candidates' regions are matched independently: both cores take a share.
  std::vector<std::optional<Detection>> measured(bolts.size());
  std::vector<BoltTest> why(bolts.size());
  std::vector<std::exception_ptr> failures(bolts.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(bolts.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      try {
        measured[i] = bolts[i].head_on_table ? measure_above_head(bolts[i], T, table, *images, &why[i])
                                             : measure_bolt(bolts[i], T, table, images, k, refines, &why[i]);
      } catch (...) {
        failures[i] = std::current_exception();
      }
    }
  });
  for (std::size_t i = 0; i < bolts.size(); ++i) {
    if (failures[i]) std::rethrow_exception(failures[i]);
    if (measured[i]) {
      out.detections.push_back(std::move(*measured[i]));
      why[i].stage = "accepted";
      why[i].reason.clear();
    }
    out.bolt_tests.push_back(std::move(why[i]));
  }
  out.times.refine_ms = clock.lap();

  register_bolts(bolts, table, out);
  out.times.cad_ms = clock.lap();
}

// Table plane: RANSAC on a strided (every 8th full-resolution pixel), voxelized copy, normal
// oriented towards the camera; plenty for a plane that fills most of the view.
std::optional<Eigen::Vector4d> PartDetector::Impl::fit_table(const Eigen::Isometry3d& T, bool have_pose, int k) const {
  const auto& cloud = last_cloud;
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  const std::uint32_t stride = static_cast<std::uint32_t>(std::max(1, 8 / k));
  for (std::uint32_t r = 0; r < cloud.height; r += stride)
    for (std::uint32_t c = 0; c < cloud.width; c += stride) {
      const auto& p = cloud.points[r * cloud.width + c];
      if (std::isfinite(p.x)) xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    }
  const pcl::PointCloud<pcl::PointXYZ>::Ptr sparse = voxelized(xyz, cfg.plane_voxel_m);
  if (sparse->size() < 50) return std::nullopt;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setOptimizeCoefficients(true);
  if (have_pose) {
    sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
    sac.setAxis(Eigen::Vector3f::UnitZ());
    sac.setEpsAngle(cfg.max_table_tilt_deg * M_PI / 180.0);
  } else {
    sac.setModelType(pcl::SACMODEL_PLANE);
  }
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setDistanceThreshold(cfg.plane_threshold_m);
  sac.setMaxIterations(300);
  sac.setInputCloud(sparse);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  sac.segment(inliers, coefficients);
  if (coefficients.values.size() != 4 || inliers.indices.size() <= sparse->size() / 5) return std::nullopt;
  Eigen::Vector4d plane(coefficients.values[0], coefficients.values[1], coefficients.values[2], coefficients.values[3]);
  plane /= plane.head<3>().norm();
  if (plane.head<3>().dot(T.translation()) + plane[3] < 0) plane = -plane;
  return plane;
}

// The colour-marked fixture from the colour search's blob: its footprint is where the blob's rays
// meet both the plane of its top and the table (see colour_blob.hpp). Returns the blob's mask,
// grown, whose pixels the clusters leave out (empty without a blob).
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

// The points between cut_min and cut_max above the table: all of them into the frame's result
// (mask and cut cloud, for the occupancy octree), and, voxelized, those not of the fixture's
// colour (also of a fixture partly out of view, which has no blob) for the clusters.
pcl::PointCloud<pcl::PointXYZ>::Ptr PartDetector::Impl::height_cut(const TablePlane& table, int k,
                                                                   const cv::Mat& fixture_mask,
                                                                   const cv::Mat& colour_half, FrameResult& out) const {
  const auto& cloud = last_cloud;
  out.height_cut_mask = cv::Mat::zeros(static_cast<int>(cloud.height), static_cast<int>(cloud.width), CV_8U);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cut(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::uint32_t r = 0; r < cloud.height; ++r)
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const auto& p = cloud.points[r * cloud.width + c];
      if (!std::isfinite(p.x)) continue;
      const double h = table.height(Vector3d(p.x, p.y, p.z));
      if (h < cfg.cut_min_m || h > cfg.cut_max_m) continue;
      out.height_cut_mask.at<uchar>(static_cast<int>(r), static_cast<int>(c)) = 255;
      out.cut_points_base.emplace_back(p.x, p.y, p.z);
      const int u = static_cast<int>(full_resolution_pixel(k, static_cast<int>(c))),
                v = static_cast<int>(full_resolution_pixel(k, static_cast<int>(r)));
      if (!fixture_mask.empty() && fixture_mask.at<uchar>(v, u)) continue;
      if (!colour_half.empty() &&
          colour_half.at<uchar>(std::min(v / 2, colour_half.rows - 1), std::min(u / 2, colour_half.cols - 1)))
        continue;
      cut->push_back(pcl::PointXYZ(p.x, p.y, p.z));
    }
  return voxelized(cut, cfg.voxel_m);
}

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

}  // namespace

// Clusters of the cut cloud, and which of them are bolts (on the coarse cloud); the verdict on
// each one turned down goes to `tests`.
std::vector<PartDetector::Impl::Candidate> PartDetector::Impl::bolt_candidates(
    const pcl::PointCloud<pcl::PointXYZ>::Ptr& voxels, const TablePlane& table, bool refines,
    std::vector<BoltTest>& tests) const {
  std::vector<Candidate> candidates, heads;
  std::vector<std::vector<Vector3d>> all_clusters;
  if (voxels->size() >= static_cast<std::size_t>(cfg.min_cluster_points)) {
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(voxels);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(cfg.cluster_tolerance_m);
    ec.setMinClusterSize(cfg.min_cluster_points);
    ec.setMaxClusterSize(1000000);
    ec.setSearchMethod(tree);
    ec.setInputCloud(voxels);
    std::vector<pcl::PointIndices> clusters;
    ec.extract(clusters);
    for (const auto& cluster : clusters) {
      std::vector<Vector3d> points;
      points.reserve(cluster.indices.size());
      for (int i : cluster.indices) points.push_back(voxels->points[i].getVector3fMap().cast<double>());
      all_clusters.push_back(points);
      const auto top = measure_top_face(points, table, cfg);
      if (top && (refines ? has_bolt_size(*top, cfg, kCoarseSlack) : looks_like_bolt(*top, cfg))) {
        candidates.push_back({*top, std::move(points)});
      } else if (top && refines && top->height <= kMaxHeadHeightM && top->extent >= cfg.bolt_min_head_m &&
                 top->extent <= cfg.bolt_max_head_m * kCoarseSlack) {
        heads.push_back({*top, std::move(points), true});
      } else if (top) {
        std::string reason = bolt_size_failure(*top, cfg, refines ? kCoarseSlack : 1.0);
        if (reason.empty()) reason = "widens below its top (shoulder / top width > bolt_max_shoulder_ratio)";
        tests.push_back(rejection(*top, "coarse", std::move(reason)));
      }
    }
  }
  // A bolt's shank, seen below its head in a tilted view, can come apart as a cluster of its own:
  // a lower candidate standing under a higher one is part of it.
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.top.height > b.top.height; });
  std::vector<Candidate> bolts;
  for (Candidate& c : candidates) {
    bool under_another = false;
    for (const Candidate& kept : bolts) {
      under_another |= (table.coords(c.top.centre) - table.coords(kept.top.centre)).norm() < 0.5 * cfg.bolt_max_head_m;
    }
    if (!under_another)
      bolts.push_back(std::move(c));
    else
      tests.push_back(rejection(c.top, "under_another", "stands under a taller candidate (its shank)"));
  }
  // A head on the table seeds a look above it only where nothing wider stands over it (the foot
  // of a can or a box seen as a cluster of its own has the rest of that part above it).
  const double reach = 0.5 * cfg.bolt_max_head_m;
  const auto under_something_wider = [&](const Candidate& h) {
    const Eigen::Vector2d axis = table.coords(h.top.centre);
    for (const auto& cluster : all_clusters) {
      bool above = false;
      double widest = 0;
      for (const Vector3d& p : cluster) {
        const double r = (table.coords(p) - axis).norm();
        above |= r <= reach && table.height(p) > h.top.height + 0.006;
        widest = std::max(widest, r);
      }
      if (above && widest > reach + 0.003) return true;
    }
    return false;
  };
  const std::size_t standing = bolts.size();
  for (Candidate& h : heads) {
    bool under_another = false;
    for (std::size_t i = 0; i < standing; ++i)
      under_another |= (table.coords(h.top.centre) - table.coords(bolts[i].top.centre)).norm() < cfg.bolt_max_head_m;
    if (under_another)
      tests.push_back(rejection(h.top, "under_another", "a head on the table under a standing candidate"));
    else if (under_something_wider(h))
      tests.push_back(rejection(h.top, "under_wider", "the foot of something wider above it"));
    else
      bolts.push_back(std::move(h));
  }
  return bolts;
}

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

void PartDetector::save_last_cloud(const std::string& path) const {
  const auto& cloud = impl_->last_cloud;
  const bool ply = path.size() > 4 && path.substr(path.size() - 4) == ".ply";
  const int rc = ply ? pcl::io::savePLYFileBinary(path, cloud) : pcl::io::savePCDFileBinary(path, cloud);
  if (rc != 0) throw std::runtime_error(path + ": cannot write the cloud");
}

}  // namespace vfix::perception
