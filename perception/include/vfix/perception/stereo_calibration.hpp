#pragma once
// A calibrated stereo pair: each camera's intrinsics and rectification, as ROS camera_info
// carries them (and OpenCV's stereo_calib files).

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace vfix::perception {

/// Plausibility bounds a calibration must meet (validate()): a lens's distortion coefficients, a
/// stereo rig's baseline [m].
constexpr double kMaxDistortionCoefficient = 1000.0;
constexpr double kMinBaselineM = 0.001, kMaxBaselineM = 10.0;

/// One camera of a rectified pair, in ROS camera_info terms (pixels; REP 103 optical frame:
/// x right, y down, z forward).
struct CameraInfo {
  std::string camera_name;
  cv::Size image_size;
  cv::Matx33d K;                               ///< Camera matrix of the raw image.
  std::string distortion_model = "plumb_bob";  ///< plumb_bob (5 coefficients) or rational_polynomial (8).
  std::vector<double> D;                       ///< Distortion coefficients of the raw image.
  cv::Matx33d R = cv::Matx33d::eye();          ///< Rectification rotation (raw optical frame -> rectified).
  cv::Matx34d P;                               ///< Projection in the rectified frame; right: P(0,3) = Tx = -fx * B.
};

struct StereoCalibration {
  CameraInfo left, right;
  /// Pose of the right camera in the left one's frame (x_right = R * x_left + T), when known
  /// (OpenCV files carry it; ROS camera_info carries only the rectified baseline).
  std::optional<cv::Matx33d> R_right_left;
  std::optional<cv::Vec3d> T_right_left_m;

  /// Rectified focal length [px] and baseline [m] (from the right projection's Tx).
  double focal_px() const { return left.P(0, 0); }
  double baseline_m() const { return -right.P(0, 3) / right.P(0, 0); }
  /// The reprojection matrix of cv::reprojectImageTo3D for this pair's rectified images.
  cv::Matx44d Q() const;
  /// True when the images need no remapping: no distortion, identity rectification, P = [K|.].
  bool already_rectified() const;
  /// Throws std::invalid_argument naming `source` and the field when sizes differ, a matrix is not
  /// finite, focal lengths are not positive or the baseline is not positive.
  void validate(const std::string& source) const;
};

/// Reads a ROS camera_info YAML pair (calib/left.yaml and calib/right.yaml). Errors
/// (std::runtime_error) name the file and the field and say what was expected.
StereoCalibration load_ros_stereo(const std::string& left_yaml, const std::string& right_yaml);
void write_ros_camera_info(const CameraInfo& camera, const std::string& path);

/// Reads OpenCV stereo_calib files: intrinsics.yml (M1 D1 M2 D2) and extrinsics.yml (R T R1 R2 P1 P2 Q).
StereoCalibration load_opencv_stereo(const std::string& intrinsics_yml, const std::string& extrinsics_yml);
/// vfix's check of an OpenCV calibration file before cv::FileStorage reads it (load_opencv_stereo
/// calls it): at most 1 MiB, no n-dimensional matrix, every rows/cols an integer 1..16 (FileStorage
/// allocates what a file claims). Throws std::runtime_error naming the file.
void check_opencv_calibration_file(const std::string& path);
void write_opencv_stereo(const StereoCalibration& calib, const std::string& intrinsics_yml,
                         const std::string& extrinsics_yml);

/// A calibration folder: DIR/left.yaml + right.yaml (ROS camera_info), else DIR/intrinsics.yml +
/// extrinsics.yml (OpenCV); an error lists what was looked for.
StereoCalibration load_stereo_calibration(const std::string& dir);

/// A dataset's calibration: load_stereo_calibration(DIR/calib).
StereoCalibration load_dataset_calibration(const std::string& dataset_dir);

}  // namespace vfix::perception
