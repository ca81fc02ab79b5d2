#pragma once
// One stereo frame in, the task's parts out (base frame, or camera frame without a pose).

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vfix/constraints/triangle_mesh.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::perception {

struct Detection {
  std::string class_name;
  /// The part's frame in the base frame: for a bolt with a CAD model, the registered model's
  /// (registered, with how well it fits the part's points); for the colour-marked part, on the
  /// table at its footprint's centre, x along the long side (up to half a turn), z up. `mesh`: the
  /// task's model for the class, in that frame.
  std::optional<Eigen::Isometry3d> T_base_part;
  std::shared_ptr<const constraints::TriangleMesh> mesh;
  bool registered = false;
  double cad_rmse_m = 0, cad_inlier_ratio = 0;
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();  ///< Reference point [m]: bolt head top centre, fixture top centre.
  cv::Rect image_box;                                ///< In the rectified left image.
  cv::RotatedRect image_oriented_box;                ///< The colour blob's oriented rectangle (colour-marked parts).
  int support = 0;                                   ///< Points (bolts) or pixels (fixture) behind it.
};

/// Wall time of each stage [ms] of one frame, and of the whole frame: less than the stages' sum,
/// since the colour search runs beside the cloud and the table fit.
/// Each stage's compute time for one frame [ms]; wall_ms is the frame's elapsed time (stages
/// overlap on two threads, so they add up to more).
struct StageTimes {
  double rectify_ms = 0, disparity_ms = 0, cloud_ms = 0, plane_ms = 0, cut_ms = 0, clusters_ms = 0, colour_ms = 0,
         refine_ms = 0, cad_ms = 0;
  double wall_ms = 0;
};

/// A standing cluster the bolt tests looked at, and their verdict: what `vfix detect --explain`
/// writes, so a user can tell which check a missed part failed, or what a false one measured.
struct BoltTest {
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();  ///< Its top face's centre [m].
  /// "accepted", or where it was turned down: "coarse" (the size test on the reduced grid), "under_another" (below a
  /// taller candidate), "under_wider" (a head-sized foot of something wider), "fine" (the full-resolution shape test),
  /// "above_head" (nothing bolt-like above a head on the table), "view_edge" (seen only in part by a camera).
  std::string stage;
  std::string reason;  ///< The check that failed, with its value and limit (empty when accepted).
  double height_m = 0, top_width_m = 0, shoulder_m = 0;
  double fill = -1;  ///< Share of the top's image with a match (-1: not measured).
  double rectangularity = 0;
  /// The cluster's side below its top, in bands of 4 mm from the top down: (band's middle height
  /// [m], radius from the top's axis that 90 % of its coarse points lie within [m], points).
  std::vector<Eigen::Vector3d> profile;
};

struct FrameResult {
  std::vector<Detection> detections;
  std::vector<BoltTest> bolt_tests;  ///< Every standing cluster's verdict (see BoltTest).
  StageTimes times;
  bool table_found = false;
  Eigen::Vector4d table_plane_base = Eigen::Vector4d::Zero();  ///< n.x + d = 0, n up (towards the camera).
  cv::Mat left_rect;                                           ///< For overlays.
  cv::Mat disparity;            ///< CV_32F, full-resolution pixels, on the coarse grid; NaN where none.
  cv::Vec2i disparity_band_px;  ///< Smallest disparity and count searched (full resolution).
  cv::Mat height_cut_mask;      ///< CV_8U on the coarse grid, 255 where a point lies in the height band.
  std::vector<Eigen::Vector3f> cut_points_base;  ///< The height-cut cloud (for the occupancy octree).
};

/// An organized cloud in the base frame, row-major, NaN where a pixel has no point.
struct OrganizedCloud {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> points_base;
};

class PartDetector {
 public:
  PartDetector(const StereoCalibration& calibration, const DetectorConfig& config);
  ~PartDetector();
  PartDetector(const PartDetector&) = delete;
  PartDetector& operator=(const PartDetector&) = delete;

  /// T_base_camera: the left optical frame in the base frame; without it results are in the
  /// camera frame and the table's "up" is its normal towards the camera. After a frame with a
  /// table, the next frame searches only the disparities of the work volume above that table.
  FrameResult detect(const cv::Mat& left_raw, const cv::Mat& right_raw,
                     const std::optional<Eigen::Isometry3d>& T_base_camera);

  /// The stages after the cloud alone (plane, height cut, clusters, bolts; no colour, no
  /// full-resolution refinement) on an organized cloud from elsewhere, e.g. a synthetic one.
  FrameResult detect_in_cloud(const OrganizedCloud& cloud, const std::optional<Eigen::Isometry3d>& T_base_camera);

  /// Writes the last frame's base-frame cloud (PLY or PCD by extension).
  void save_last_cloud(const std::string& path) const;

  const DetectorConfig& config() const;

  /// Whether a part at p_base, of this radius around it [m], should show whole in the next frame
  /// taken from T_base_camera: inside the left image (20 px from its edges) and the right one,
  /// within the depth range and clear of the self filter. A tracker counts a miss only for such parts (an
  /// eye-in-hand camera looks away, and its gripper hides what it grasps).
  bool expects_to_see(const Eigen::Vector3d& p_base, const Eigen::Isometry3d& T_base_camera,
                      double radius_m = 0.0) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vfix::perception
