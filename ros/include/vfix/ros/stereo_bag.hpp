#pragma once
// Stereo recordings as ROS 1 bags: sensor_msgs/Image + sensor_msgs/CameraInfo for each camera,
// the camera's pose from /tf and /tf_static. Read for `vfix detect FILE.bag`, written by
// `vfix render-dataset --bag`. No ROS header is included here: callers see OpenCV and Eigen only.

#include <Eigen/Geometry>
#include <cstddef>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "vfix/perception/dataset.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::ros_bridge {

/// Where a stereo pair lives in a bag, and the frame results are expressed in.
struct StereoTopics {
  std::string left_image = "/stereo/left/image_raw";
  std::string left_info = "/stereo/left/camera_info";
  std::string right_image = "/stereo/right/image_raw";
  std::string right_info = "/stereo/right/camera_info";
  std::string base_frame = "base_link";
};

struct StereoBagOptions {
  StereoTopics topics;
  /// The images are already rectified (image_rect topics, whose CameraInfo still describes the
  /// raw camera): use P as the camera matrix, no distortion, identity R. Without it the
  /// CameraInfo decides (identity R, zero D and P = [K|t] mean rectified).
  bool rectified = false;
  /// Largest interval [s] between two transforms of a moving link that a camera pose may be
  /// interpolated across; a longer one is a tf gap, reported as an error.
  double max_tf_gap_s = 0.2;
};

/// One stereo pair, paired by header stamp.
struct BagStereoFrame {
  double stamp_s = 0;                              ///< The images' header stamp [s].
  std::string stamp_text;                          ///< The same stamp exactly, "SECONDS.NANOSECONDS".
  cv::Mat left, right;                             ///< 8-bit BGR (colour and Bayer encodings) or 8-bit grey (mono).
  std::optional<Eigen::Isometry3d> T_base_camera;  ///< Left optical frame in the base frame (from tf).
};

/// Reads the stereo pairs of a bag in the order they were recorded. Every error
/// (std::runtime_error) names the bag, the topic and, for a message, its stamp: a missing topic
/// (with the topics the bag has), a topic of another type, images without a CameraInfo, images
/// whose size differs from their CameraInfo's, an encoding that is not mono8/mono16/bgr8/rgb8/
/// bgra8/rgba8/bayer_*8, a camera frame tf does not connect to the base frame, a tf gap.
class StereoBagReader {
 public:
  StereoBagReader(const std::string& bag_path, const StereoBagOptions& options);
  ~StereoBagReader();
  StereoBagReader(const StereoBagReader&) = delete;
  StereoBagReader& operator=(const StereoBagReader&) = delete;

  const perception::StereoCalibration& calibration() const;
  /// The left CameraInfo's frame (the left image's, when the CameraInfo names none).
  const std::string& camera_frame() const;
  /// False when the bag has no tf at all: poses are then absent and results in the camera frame.
  bool has_camera_poses() const;
  /// Left images in the bag (an upper bound on the pairs, for progress output).
  std::size_t left_image_count() const;

  /// The next complete pair; false when the bag is exhausted.
  bool next(BagStereoFrame* frame);
  /// Images for which no partner with the same header stamp was found (so far).
  std::size_t unpaired_images() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// vfix's check of a bag's structure before librosbag reads it (StereoBagReader calls it):
/// the format 2.0 magic; every record's lengths, header fields and data within the file (headers
/// at most 1 MiB); the bag header's index position and counts; each chunk's claimed size (at most
/// 1 GiB; exactly its length when uncompressed) and compression (none, bz2, lz4); in uncompressed
/// chunks every record, and every index entry pointing at a message of its connection; each
/// connection's header as fields. librosbag trusts all of these. Throws std::runtime_error naming
/// the file and the byte offset. What bz2 and lz4 chunks unpack to is not checked.
void check_bag_file(const std::string& path);

struct DatasetBagOptions {
  StereoTopics topics;
  std::string tool_frame = "tool0";  ///< The eye-in-hand chain: base -> tool (moving) -> camera.
  std::string camera_frame = "left_camera_optical_frame";
  Eigen::Isometry3d T_tool_camera = Eigen::Isometry3d::Identity();
  /// ROS time of the dataset's stamp 0 [s]: a bag's stamps must be positive (time zero means
  /// "unset" to tf), and datasets start at 0.
  double stamp_offset_s = 1.0;
};

/// Writes a dataset (a folder's images, calibration and camera poses) as a bag: bgr8 images and
/// CameraInfo on both cameras' topics, /tf (base -> tool) at every frame and /tf_static (tool ->
/// camera). Throws std::runtime_error naming the bag or the image that failed.
void write_dataset_bag(const perception::Dataset& dataset, const std::string& bag_path,
                       const DatasetBagOptions& options);

}  // namespace vfix::ros_bridge
