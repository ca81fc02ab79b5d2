#pragma once
// A recorded stereo dataset on disk (data/README.md documents the layout):
//   calib/left.yaml + calib/right.yaml (ROS camera_info), or calib/intrinsics.yml + extrinsics.yml
//   frames.csv          stamp,left,right (seconds; image paths relative to the dataset folder)
//   camera_poses.txt    optional, TUM: stamp tx ty tz qx qy qz qw (left optical frame in the base frame)
//   ground_truth.csv    optional, evaluation only: stamp,id,class,x,y,z (base frame)

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::perception {

struct DatasetFrame {
  double stamp_s = 0;
  std::string left_path, right_path;               ///< Absolute (resolved against the dataset folder).
  std::optional<Eigen::Isometry3d> T_base_camera;  ///< Left optical frame in the base frame.
};

struct GroundTruthPart {
  double stamp_s = 0;
  int id = 0;
  std::string class_name;
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();
};

struct Dataset {
  std::string dir;
  StereoCalibration calibration;
  std::vector<DatasetFrame> frames;
  bool has_camera_poses = false;  ///< Without them, results are in the camera frame.
  std::vector<GroundTruthPart> ground_truth;
};

/// Reads a dataset folder. Every error (std::runtime_error) names the file, the line or field,
/// and what was expected: a missing or malformed file, an image path that does not exist, a
/// pose for a stamp that has no frame or a frame without a pose, a non-unit quaternion.
Dataset load_dataset(const std::string& dir);

/// Writers for datasets made by vfix render-dataset (paths in frames.csv relative to dir).
void write_frames_csv(const std::string& path, const std::vector<DatasetFrame>& frames, const std::string& dir);
void write_camera_poses(const std::string& path, const std::vector<DatasetFrame>& frames);
void write_ground_truth(const std::string& path, const std::vector<GroundTruthPart>& parts);

/// An image file, decoded with OpenCV's `flags` (cv::IMREAD_*); throws std::runtime_error naming
/// the file when it cannot be read, is a truncated JPEG or PNG, or cannot be decoded.
cv::Mat read_image(const std::string& path, int flags);

}  // namespace vfix::perception
