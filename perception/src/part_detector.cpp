// The per-frame pipeline. The only translation unit of perception that includes PCL's
// segmentation headers: keep it that way (they cost seconds to compile).
#include "vfix/perception/part_detector.hpp"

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
#include <optional>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "colour_blob.hpp"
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

// An orthonormal basis (e1, e2) of the plane with normal n.
void plane_basis(const Vector3d& n, Vector3d* e1, Vector3d* e2) {
  const Vector3d a = std::abs(n.x()) < 0.9 ? Vector3d::UnitX() : Vector3d::UnitY();
  *e1 = n.cross(a).normalized();
  *e2 = n.cross(*e1);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace

struct PartDetector::Impl {
  StereoCalibration calib;
  DetectorConfig cfg;
  StereoRectifier rectifier;
  DisparityMatcher matcher;
  pcl::PointCloud<pcl::PointXYZRGB> last_cloud;

  static DisparityConfig banded(const StereoCalibration& c, DetectorConfig cfg) {
    cfg.validate();
    const double fb = c.focal_px() * c.baseline_m();
    DisparityConfig d = cfg.disparity;
    d.min_disparity = std::max(0, static_cast<int>(std::floor(fb / cfg.max_depth_m)));
    const int span = static_cast<int>(std::ceil(fb / cfg.min_depth_m)) - d.min_disparity;
    d.num_disparities = std::max(16, (span + 15) / 16 * 16);
    return d;
  }

  Impl(const StereoCalibration& c, const DetectorConfig& config)
      : calib(c), cfg(config), rectifier(c), matcher(banded(c, config)), full_band(matcher.config()) {}

  DisparityConfig full_band;                 // from the configured depth range
  std::optional<Eigen::Vector4d> last_table;  // base frame, from the previous frame

  // The disparity band of the work volume (heights from just below the table to above the cut)
  // as this frame sees it, when the table is known from the previous frame: the depth range of a
  // grid of pixel rays between those two planes. Falls back to the full band.
  void choose_band(const Eigen::Isometry3d& T) {
    DisparityConfig want = full_band;
    if (last_table) {
      const Vector3d n = last_table->head<3>();
      const double d = (*last_table)[3];
      const double fb = calib.focal_px() * calib.baseline_m();
      double lo = 1e9, hi = 0;
      bool ok = true;
      const int w = calib.left.image_size.width, h = calib.left.image_size.height;
      for (int i = 0; i <= 8 && ok; ++i)
        for (int j = 0; j <= 8 && ok; ++j) {
          Vector3d o, dir;
          pixel_ray(T, (w - 1) * i / 8.0, (h - 1) * j / 8.0, &o, &dir);
          const double denom = n.dot(dir);
          if (denom > -1e-3) {  // this ray never meets the table in front of the camera
            ok = false;
            break;
          }
          for (const double height : {-kBandBelowTable, cfg.cut_max_m + kBandAboveCut}) {
            const double t = (height - d - n.dot(o)) / denom;
            const double depth = t * dir.dot(T.linear().col(2));
            if (depth <= 0) ok = false;
            lo = std::min(lo, fb / depth);
            hi = std::max(hi, fb / depth);
          }
        }
      if (ok) {
        want.min_disparity = std::max(full_band.min_disparity, static_cast<int>(std::floor(lo)) - kBandMarginPx);
        const int top = std::min(full_band.min_disparity + full_band.num_disparities, static_cast<int>(std::ceil(hi)) + kBandMarginPx);
        want.num_disparities = std::max(16, (top - want.min_disparity + 15) / 16 * 16);
      }
    }
    const DisparityConfig& have = matcher.config();
    if (want.min_disparity != have.min_disparity || want.num_disparities != have.num_disparities) {
      matcher = DisparityMatcher(want);
    }
  }
  static constexpr double kBandBelowTable = 0.02, kBandAboveCut = 0.01;
  static constexpr int kBandMarginPx = 8;

  // Ray through pixel (u, v) of the rectified left image, in the base frame.
  void pixel_ray(const Eigen::Isometry3d& T, double u, double v, Vector3d* origin, Vector3d* dir) const {
    const double f = calib.focal_px(), cx = calib.left.P(0, 2), cy = calib.left.P(1, 2);
    *origin = T.translation();
    *dir = (T.linear() * Vector3d((u - cx) / f, (v - cy) / f, 1.0)).normalized();
  }
};

PartDetector::PartDetector(const StereoCalibration& calibration, const DetectorConfig& config)
    : impl_(std::make_unique<Impl>(calibration, config)) {}
PartDetector::~PartDetector() = default;
const DetectorConfig& PartDetector::config() const { return impl_->cfg; }

FrameResult PartDetector::detect(const cv::Mat& left_raw, const cv::Mat& right_raw,
                                 const std::optional<Eigen::Isometry3d>& pose) {
  Impl& s = *impl_;
  const DetectorConfig& cfg = s.cfg;
  const Eigen::Isometry3d T = pose.value_or(Eigen::Isometry3d::Identity());
  FrameResult out;
  Stopwatch clock;

  cv::Mat right_rect;
  s.rectifier.rectify(left_raw, right_raw, &out.left_rect, &right_rect);
  out.times.rectify = clock.lap();

  s.choose_band(T);
  out.disparity_band_px = {s.matcher.config().min_disparity, s.matcher.config().num_disparities};
  out.disparity = s.matcher.compute(out.left_rect, right_rect);
  out.times.disparity = clock.lap();

  // Organized cloud in the base frame, one point per (strided) pixel.
  const double f = s.calib.focal_px(), fb = f * s.calib.baseline_m();
  const double cx = s.calib.left.P(0, 2), cy = s.calib.left.P(1, 2);
  const int stride = cfg.cloud_stride;
  auto& cloud = s.last_cloud;
  cloud.width = static_cast<std::uint32_t>(out.disparity.cols / stride);
  cloud.height = static_cast<std::uint32_t>(out.disparity.rows / stride);
  cloud.is_dense = false;
  cloud.points.resize(static_cast<std::size_t>(cloud.width) * cloud.height);
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Vector3f t = T.translation().cast<float>();
  const bool colour = out.left_rect.channels() == 3;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const int v = static_cast<int>(r) * stride;
    const float* drow = out.disparity.ptr<float>(v);
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const int u = static_cast<int>(c) * stride;
      pcl::PointXYZRGB& p = cloud.points[r * cloud.width + c];
      const float d = drow[u];
      if (!(d > 0.0f)) {
        p.x = p.y = p.z = std::numeric_limits<float>::quiet_NaN();
        continue;
      }
      const float z = static_cast<float>(fb / d);
      const Vector3f pb = R * Vector3f(static_cast<float>((u - cx) / f) * z, static_cast<float>((v - cy) / f) * z, z) + t;
      p.x = pb.x();
      p.y = pb.y();
      p.z = pb.z();
      if (colour) {
        const cv::Vec3b bgr = out.left_rect.at<cv::Vec3b>(v, u);
        p.b = bgr[0];
        p.g = bgr[1];
        p.r = bgr[2];
      } else {
        p.r = p.g = p.b = out.left_rect.at<uchar>(v, u);
      }
    }
  }
  out.times.cloud = clock.lap();

  // Table plane: RANSAC on a voxelized copy, normal oriented towards the camera.
  {
    // Every 4th point in both directions is plenty for a plane filling most of the view.
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
    xyz->reserve(cloud.size() / 16);
    for (std::uint32_t r = 0; r < cloud.height; r += 4)
      for (std::uint32_t c = 0; c < cloud.width; c += 4) {
        const auto& p = cloud.points[r * cloud.width + c];
        if (std::isfinite(p.x)) xyz->push_back(pcl::PointXYZ(p.x, p.y, p.z));
      }
    pcl::PointCloud<pcl::PointXYZ>::Ptr sparse(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(xyz);
    grid.setLeafSize(static_cast<float>(cfg.plane_voxel_m), static_cast<float>(cfg.plane_voxel_m),
                     static_cast<float>(cfg.plane_voxel_m));
    grid.filter(*sparse);
    if (sparse->size() >= 50) {
      pcl::SACSegmentation<pcl::PointXYZ> sac;
      sac.setOptimizeCoefficients(true);
      if (pose) {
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
      if (coefficients.values.size() == 4 && inliers.indices.size() > sparse->size() / 5) {
        Eigen::Vector4d plane(coefficients.values[0], coefficients.values[1], coefficients.values[2],
                              coefficients.values[3]);
        plane /= plane.head<3>().norm();
        if (plane.head<3>().dot(T.translation()) + plane[3] < 0) plane = -plane;
        out.table_plane_base = plane;
        out.table_found = true;
      }
    }
  }
  out.times.plane = clock.lap();
  if (!out.table_found) {
    s.last_table.reset();
    return out;
  }
  s.last_table = out.table_plane_base;
  const Vector3d n = out.table_plane_base.head<3>();
  const double plane_d = out.table_plane_base[3];
  Vector3d e1, e2;
  plane_basis(n, &e1, &e2);

  // The colour-marked fixture, first: its pixels are kept out of the clusters. Its footprint is
  // where the blob's rays meet both the plane of its top and the table (see colour_blob.hpp).
  cv::Mat fixture_mask;
  {
    const std::optional<ColourBlob> blob = find_colour_blob(out.left_rect, cfg);
    if (blob) {
      cv::dilate(blob->mask, fixture_mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(15, 15)));
      std::vector<cv::Point2f> on_top, on_table;
      for (const cv::Point& px : blob->hull) {
        Vector3d o, dir;
        s.pixel_ray(T, px.x, px.y, &o, &dir);
        const double denom = n.dot(dir);
        if (std::abs(denom) < 1e-6) continue;
        for (const double h : {cfg.fixture_height_m, 0.0}) {
          const double tt = (h - plane_d - n.dot(o)) / denom;
          const Vector3d q = o + tt * dir;
          (h > 0 ? on_top : on_table).emplace_back(static_cast<float>(q.dot(e1)), static_cast<float>(q.dot(e2)));
        }
      }
      std::vector<cv::Point2f> footprint;
      if (on_top.size() >= 3 && on_table.size() >= 3) {
        // Plane coordinates in millimetres keep OpenCV's float geometry well conditioned.
        for (auto* poly : {&on_top, &on_table})
          for (auto& q : *poly) q *= 1000.0f;
        std::vector<cv::Point2f> hull_top, hull_table;
        cv::convexHull(on_top, hull_top);
        cv::convexHull(on_table, hull_table);
        cv::intersectConvexConvex(hull_top, hull_table, footprint, true);
      }
      if (footprint.size() >= 3) {
        const cv::Moments m = cv::moments(footprint);
        if (m.m00 > 0) {
          const double a = m.m10 / m.m00 / 1000.0, b = m.m01 / m.m00 / 1000.0;
          // The point of the plane z(n) = fixture height with plane coordinates (a, b).
          const Vector3d on_plane = -plane_d * n + a * e1 + b * e2;
          Detection det;
          det.class_name = cfg.fixture_class;
          det.p_base = on_plane + cfg.fixture_height_m * n;
          det.image_box = blob->box;
          det.support = blob->area_px;
          out.detections.push_back(det);
        }
      }
    }
  }
  out.times.colour = clock.lap();

  // Height cut.
  out.height_cut_mask = cv::Mat::zeros(out.disparity.size(), CV_8U);
  pcl::PointCloud<pcl::PointXYZ>::Ptr cut(new pcl::PointCloud<pcl::PointXYZ>);
  std::vector<int> cut_pixel;  // v * cols + u of each cut point
  for (std::uint32_t r = 0; r < cloud.height; ++r)
    for (std::uint32_t c = 0; c < cloud.width; ++c) {
      const auto& p = cloud.points[r * cloud.width + c];
      if (!std::isfinite(p.x)) continue;
      const double h = n.dot(Vector3d(p.x, p.y, p.z)) + plane_d;
      if (h < cfg.cut_min_m || h > cfg.cut_max_m) continue;
      const int u = static_cast<int>(c) * stride, v = static_cast<int>(r) * stride;
      out.height_cut_mask.at<uchar>(v, u) = 255;
      out.cut_points_base.emplace_back(p.x, p.y, p.z);
      if (!fixture_mask.empty() && fixture_mask.at<uchar>(v, u)) continue;
      cut->push_back(pcl::PointXYZ(p.x, p.y, p.z));
      cut_pixel.push_back(v * out.disparity.cols + u);
    }
  pcl::PointCloud<pcl::PointXYZ>::Ptr voxels(new pcl::PointCloud<pcl::PointXYZ>);
  {
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setInputCloud(cut);
    grid.setLeafSize(static_cast<float>(cfg.voxel_m), static_cast<float>(cfg.voxel_m), static_cast<float>(cfg.voxel_m));
    grid.filter(*voxels);
  }
  out.times.cut = clock.lap();

  // Clusters, and which of them are bolts.
  std::vector<Detection> bolts;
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
      std::vector<double> heights;
      heights.reserve(cluster.indices.size());
      for (int i : cluster.indices) heights.push_back(n.dot(voxels->points[i].getVector3fMap().cast<double>()) + plane_d);
      // The top face: start from the 90th percentile of heights (robust to stray voxels above the
      // head), then take the median of the points near it twice, so the estimate sits in the
      // middle of the flat top's noise rather than on its upper tail.
      double top = percentile(heights, 0.9);
      for (int pass = 0; pass < 2; ++pass) {
        std::vector<double> near_top;
        for (double h : heights)
          if (std::abs(h - top) <= 2.0 * cfg.bolt_top_slab_m) near_top.push_back(h);
        top = percentile(near_top, 0.5);
      }
      if (top < cfg.bolt_min_height_m || top > cfg.bolt_max_height_m) continue;
      std::vector<Vector3d> slab;
      for (std::size_t k = 0; k < cluster.indices.size(); ++k) {
        if (std::abs(heights[k] - top) <= cfg.bolt_top_slab_m) {
          slab.push_back(voxels->points[cluster.indices[k]].getVector3fMap().cast<double>());
        }
      }
      if (slab.size() < 4) continue;
      Vector3d centre = Vector3d::Zero();
      for (const auto& q : slab) centre += q;
      centre /= static_cast<double>(slab.size());
      // Head size: the largest horizontal extent of the top face.
      double extent = 0;
      for (const auto& q : slab) {
        const Vector3d d = q - centre;
        const double along = std::hypot(d.dot(e1), d.dot(e2));
        extent = std::max(extent, 2.0 * along);
      }
      if (extent < cfg.bolt_min_head_m || extent > cfg.bolt_max_head_m) continue;
      // A head has vertical sides: just below the top the part is no wider than the head. A ball
      // or a dome has a small flat-looking cap but widens quickly below it.
      double shoulder = 0;
      for (std::size_t k = 0; k < cluster.indices.size(); ++k) {
        if (heights[k] < top - cfg.bolt_shoulder_depth_m) continue;
        const Vector3d d = voxels->points[cluster.indices[k]].getVector3fMap().cast<double>() - centre;
        shoulder = std::max(shoulder, 2.0 * std::hypot(d.dot(e1), d.dot(e2)));
      }
      if (shoulder > cfg.bolt_max_head_m) continue;
      Detection det;
      det.class_name = cfg.bolt_class;
      // On the top face: the slab's centroid, lifted onto the median top height.
      const double h_centre = n.dot(centre) + plane_d;
      det.p_base = centre + (top - h_centre) * n;
      det.support = static_cast<int>(slab.size());
      const Eigen::Isometry3d T_camera_base = T.inverse();
      cv::Rect box;
      for (const auto& q : slab) {
        const Vector3d pc = T_camera_base * q;
        const cv::Point px(static_cast<int>(f * pc.x() / pc.z() + cx), static_cast<int>(f * pc.y() / pc.z() + cy));
        box = box.area() == 0 ? cv::Rect(px, cv::Size(1, 1)) : (box | cv::Rect(px, cv::Size(1, 1)));
      }
      det.image_box = box;
      bolts.push_back(det);
    }
  }
  // A bolt's shank, seen below its head in a tilted view, can come apart as a cluster of its own:
  // a lower candidate standing under a higher one is part of it.
  std::sort(bolts.begin(), bolts.end(), [&](const Detection& a, const Detection& b) {
    return n.dot(a.p_base) > n.dot(b.p_base);
  });
  for (const Detection& b : bolts) {
    bool under_another = false;
    for (const Detection& kept : out.detections) {
      if (kept.class_name != cfg.bolt_class) continue;
      const Vector3d d = b.p_base - kept.p_base;
      under_another |= (d - d.dot(n) * n).norm() < 0.5 * cfg.bolt_max_head_m;
    }
    if (!under_another) out.detections.push_back(b);
  }
  out.times.clusters = clock.lap();
  return out;
}

void PartDetector::save_last_cloud(const std::string& path) const {
  const auto& cloud = impl_->last_cloud;
  const bool ply = path.size() > 4 && path.substr(path.size() - 4) == ".ply";
  const int rc = ply ? pcl::io::savePLYFileBinary(path, cloud) : pcl::io::savePCDFileBinary(path, cloud);
  if (rc != 0) throw std::runtime_error(path + ": cannot write the cloud");
}

}  // namespace vfix::perception
