#pragma once
// A second stereo renderer, independent of MuJoCo, for validating perception only: POV-Ray 3.7
// (Debian's `povray`) ray-traces the same scene description with geometry, materials and light
// of its own (constructive solids instead of meshes, a procedural table, metal with threads cut
// into the shank's shading, reflections and soft shadows). Same pinhole rig and calibration as
// SimStereoCamera, so a dataset rendered either way has the same layout and ground truth.

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>

#include "vfix/sim/scene.hpp"
#include "vfix/sim/stereo_camera.hpp"

namespace vfix::sim {

/// The scene as POV-Ray scene language, seen from an optical frame (x right, y down, z forward)
/// at T_base_camera: the scene is moved into that frame and y mirrored, which is POV-Ray's own
/// left-handed camera frame (x right, y up, z forward). Pixel centres land where
/// StereoRigSpec::calibration() puts them.
std::string povray_scene(const SimScene& scene, const StereoRigSpec& rig, const Eigen::Isometry3d& T_base_camera);

class PovrayStereoCamera {
 public:
  /// Throws std::runtime_error when no `povray` is on PATH (Debian: apt install povray).
  PovrayStereoCamera(SimScene scene, const StereoRigSpec& rig, std::string work_dir);

  /// The scene to render from now on (a bolt moved between frames).
  void set_scene(const SimScene& scene) { scene_ = scene; }
  /// Renders both images (8-bit BGR) with the left optical frame at T_base_left_optical; throws
  /// std::runtime_error naming the .pov file and POV-Ray's log when a render fails.
  void render(const Eigen::Isometry3d& T_base_left_optical, cv::Mat* left_bgr, cv::Mat* right_bgr);

  const StereoRigSpec& rig() const { return rig_; }

 private:
  cv::Mat render_one(const Eigen::Isometry3d& T_base_camera, const std::string& name) const;

  SimScene scene_;
  StereoRigSpec rig_;
  std::string work_dir_;
};

}  // namespace vfix::sim
