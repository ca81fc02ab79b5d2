#pragma once
// What a real stereo camera adds to a perfect rendering, for datasets that judge the detector on
// more than a renderer's clean pixels: optical blur, sensor noise, JPEG compression (each image),
// and a rig that differs a little from its calibration (the right camera turned against where the
// calibration puts it; the left camera's pose against what the dataset's camera_poses.txt says).

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <random>

namespace vfix::sim {

/// One dataset's imperfections, drawn once (CameraImperfectionRanges::draw).
struct CameraImperfections {
  double blur_sigma_px = 0;  ///< Gaussian blur of each image [px] (0: none).
  double noise_sd = 0;       ///< Gaussian noise per pixel and channel [8-bit levels] (0: none).
  int jpeg_quality = 0;      ///< Each image passes through JPEG at this quality, 1..100 (0: not).
  /// The true right camera's pose in the calibrated right camera's frame (identity: calibrated):
  /// StereoRigSpec::T_calibrated_right_true_right.
  Eigen::Isometry3d T_calibrated_right_true_right = Eigen::Isometry3d::Identity();
  /// The true left camera's pose in the frame camera_poses.txt gives it (identity: exact).
  Eigen::Isometry3d T_stated_true_left = Eigen::Isometry3d::Identity();
};

/// Ranges the imperfections are drawn from, uniformly; [0, 0] (the default) draws nothing.
struct CameraImperfectionRanges {
  double blur_sigma_px[2] = {0, 0};
  double noise_sd[2] = {0, 0};
  int jpeg_quality[2] = {0, 0};  ///< 0 0: no JPEG pass; else both in 1..100.
  /// The right camera turned about a random axis by an angle that moves the image centre's ray by
  /// up to this much [px] (a good stereo calibration leaves about 0.2 px).
  double stereo_error_px = 0;
  /// The left camera's pose off what camera_poses.txt says: up to this far [m] and this much [rad]
  /// about a random axis (hand-eye calibration and forward kinematics).
  double pose_error_m = 0, pose_error_rad = 0;

  /// Throws std::invalid_argument naming the field: every bound finite, >= 0, min <= max, JPEG
  /// qualities 0 0 or within 1..100.
  void validate() const;
  /// Draws one dataset's imperfections; `focal_px` turns stereo_error_px into an angle.
  CameraImperfections draw(std::mt19937& rng, double focal_px) const;
};

/// Blurs, adds noise to and JPEG-compresses an 8-bit image in place, as `imperfections` says
/// (the noise from `rng`).
void degrade_image(const CameraImperfections& imperfections, std::mt19937& rng, cv::Mat* image);

}  // namespace vfix::sim
