#pragma once
// A simulated eye-in-hand stereo camera: MuJoCo renders both images offscreen (Mesa, no display).

#include <Eigen/Geometry>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vfix/perception/dataset.hpp"
#include "vfix/perception/stereo_calibration.hpp"
#include "vfix/sim/scene.hpp"

namespace vfix::sim {

struct StereoRigSpec {
  int width = 1292, height = 964;  ///< Mako G-125C
  double fovy_deg = 40.0;          ///< Vertical field of view of both cameras.
  double baseline_m = 0.06;        ///< The right camera sits this far along the left's +x.
  /// The right camera's true pose in the frame the calibration gives it: identity (the default)
  /// renders the rig exactly as calibrated; anything else is a calibration error.
  Eigen::Isometry3d T_calibrated_right_true_right = Eigen::Isometry3d::Identity();
  /// The true right camera's pose in the left optical frame.
  Eigen::Isometry3d T_left_right() const {
    return Eigen::Translation3d(baseline_m, 0, 0) * T_calibrated_right_true_right;
  }
  /// The ideal pinhole pair MuJoCo renders: no distortion, already rectified.
  perception::StereoCalibration calibration() const;
};

/// The ground truth of a rendered frame: the parts the stereo pair can measure. A bolt counts when
/// its head's top centre lies inside both images with a margin of half its head; the fixture, found
/// from the left image and the table, when all its corners are inside the left image.
std::vector<perception::GroundTruthPart> ground_truth_in_view(const SimScene& scene, const StereoRigSpec& rig,
                                                              const Eigen::Isometry3d& T_base_left, double stamp_s);

class SimStereoCamera {
 public:
  /// Loads the MJCF (which must hold cameras "left" and "right", see write_scene_mjcf) and makes
  /// an offscreen OpenGL context. Throws std::runtime_error naming the file or what failed.
  SimStereoCamera(const std::string& mjcf_path, const StereoRigSpec& rig);
  ~SimStereoCamera();
  SimStereoCamera(const SimStereoCamera&) = delete;
  SimStereoCamera& operator=(const SimStereoCamera&) = delete;

  /// Moves a mocap body (e.g. "bolt2") to a new pose in the base frame.
  void set_body_pose(const std::string& body, const Eigen::Isometry3d& T_base_body);
  /// Sets the model's joint positions (a SimWorld's state, see SimWorld::copy_joint_positions);
  /// throws std::invalid_argument when the size does not match the model.
  void set_joint_positions(const std::vector<double>& qpos);
  /// Renders both images (8-bit BGR) with the left optical frame at T_base_left_optical.
  void render(const Eigen::Isometry3d& T_base_left_optical, cv::Mat* left_bgr, cv::Mat* right_bgr);

  const StereoRigSpec& rig() const { return rig_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  StereoRigSpec rig_;
};

}  // namespace vfix::sim
