#pragma once
// The camera view a person at the master needs: the left eye-in-hand image with the fixtures and
// the tool drawn over it, shown live in a window when a display is present (OpenCV highgui), and
// otherwise written to a video file. Fed from the perception thread, one call per processed
// frame; the loop side only sets the task phase (an atomic store: wait-free).
//
// Drawn: each fixture's reference point, green where it attracts in the current phase, red where
// it repels, grey where it does nothing, sized by its distance (2 cm across at the point); the
// tool centre, a yellow cross; the phase and the frame's capture time, top left.

#include <Eigen/Geometry>
#include <atomic>
#include <memory>
#include <string>

#include "vfix/constraints/fixture_set.hpp"
#include "vfix/sim/stereo_camera.hpp"

namespace cv {
class Mat;
}

namespace vfix::sim {

enum class ViewOutput { kWindow, kVideo };

/// kWindow when DISPLAY or WAYLAND_DISPLAY is set, else kVideo.
ViewOutput view_output_for_this_machine();

class SessionView {
 public:
  /// kVideo: opens `video_path` (MPEG-4, at `frames_per_s`: a frame processed late is repeated so
  /// that the video plays in the session's time). Throws std::runtime_error naming the path when
  /// the file cannot be opened for writing.
  SessionView(const StereoRigSpec& rig, ViewOutput output, const std::string& video_path, double frames_per_s);
  ~SessionView();
  SessionView(const SessionView&) = delete;
  SessionView& operator=(const SessionView&) = delete;

  /// Loop side, wait-free: the phase the fixtures' colours follow.
  void set_phase(const constraints::TaskState& state) noexcept;

  /// Perception side: draws `left` (BGR, the rig's size) captured at `stamp_s` with the camera at
  /// T_base_camera and the tool centre at p_tool_base, with `fixtures` (may be null) over it.
  void add(double stamp_s, const cv::Mat& left, const Eigen::Isometry3d& T_base_camera,
           const Eigen::Vector3d& p_tool_base, const constraints::FixtureSet* fixtures);

  /// Frames shown or written (repeats included).
  long frames() const noexcept { return frames_; }
  ViewOutput output() const noexcept { return output_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  StereoRigSpec rig_;
  ViewOutput output_;
  double frames_per_s_;
  std::atomic<int> phase_{0}, held_track_{-1};
  long frames_ = 0;
};

}  // namespace vfix::sim
