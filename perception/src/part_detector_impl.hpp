// The detector's state and stages (PartDetector::Impl), shared by the three files that define them:
// part_detector.cpp (the frame's flow, the table, the height cut and the clusters),
// part_detector_fixture.cpp (the colour-marked fixture) and part_detector_bolts.cpp (the bolts'
// full-resolution measurement). Private to perception; PCL's segmentation headers stay out of it.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <future>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "colour_blob.hpp"
#include "geometry.hpp"
#include "vfix/perception/cad_matcher.hpp"
#include "vfix/perception/disparity.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/stereo_rectifier.hpp"

namespace vfix::perception {

namespace detail {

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

inline int round_up_16(int v) { return std::max(16, (v + 15) / 16 * 16); }

// The full-resolution pixel coordinate at the centre of cell i of a grid reduced by k.
inline double full_resolution_pixel(int k, int i) { return k * i + 0.5 * (k - 1); }

// A verdict on a bolt candidate turned down at `stage` (see BoltTest), with its top's measurements.
BoltTest rejection(const TopFace& top, const char* stage, std::string reason);

}  // namespace detail

using detail::full_resolution_pixel;
using detail::rejection;
using detail::round_up_16;
using detail::Stopwatch;

using Eigen::Vector3d;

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
    // A head on the table under this candidate: if this one fails the full-resolution test (the
    // shank's end of a bolt on its head, measured from a coarse top too sparse to centre the
    // region), the full resolution looks above the head instead.
    std::optional<TopFace> head_below;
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

  Impl(const StereoCalibration& c, const DetectorConfig& config);

  double fb() const { return calib.focal_px() * calib.baseline_m(); }

  // The self filter's box is fixed in the camera frame, so its image is a fixed region: the
  // convex hull of its projected corners (corners behind the camera are pulled in front of it).
  cv::Mat self_filter_mask() const;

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

  cv::Vec2i work_volume_band(const Eigen::Isometry3d& T) const;

  // Full-resolution disparity of a region of the left image over a band [lo, hi]. The right crop
  // is shifted left by lo, so the matcher searches 0..hi-lo and needs only that much extra width
  // (OpenCV leaves the first num_disparities columns of its input without a value).
  cv::Mat region_disparity(const cv::Mat& left_grey, const cv::Mat& right_grey, const cv::Rect& roi, int lo,
                           int hi) const;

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

  std::optional<Detection> fixture_from_blob(const ColourBlob& blob, const cv::Mat& grown_mask,
                                             const Eigen::Isometry3d& T, const TablePlane& table,
                                             double height_m) const;
};

}  // namespace vfix::perception
