#pragma once
// The eyes of the simulated human operator: what a person watching the left eye-in-hand image on
// a monitor takes from it. The image's content is geometry (the reference points of the parts it
// shows, in the camera's optical frame, REP 105: x right, y down, z forward); the eyes turn it into
// estimates with a person's errors, at a person's pace:
// - across the image, a small angular error (about a millimetre at 0.4 m);
// - along the viewing ray, a large error: a bias per part drawn once per trial (depth judged from
//   a flat monitor with monocular cues), plus glance-to-glance noise;
// - a glance every 1 / glance_hz seconds takes the newest image on the monitor, and what it saw
//   is known reaction_s later;
// - what the image does not show (out of view, occluded) is not estimated at all.
// Sources for the figures: docs/teleop.md, "The human operator model".

#include <Eigen/Geometry>
#include <deque>
#include <map>
#include <optional>
#include <random>
#include <vector>

namespace vfix::sim {

class SimWorld;
struct StereoRigSpec;

struct EyesConfig {
  double lateral_sd_rad = 0.0025;   ///< Across the image: 1 mm at 0.4 m.
  double depth_bias_sd_m = 0.006;   ///< Along the ray, per part, held for the whole trial.
  double depth_noise_sd_m = 0.002;  ///< Along the ray, per glance.
  double glance_hz = 3.0;           ///< Fixations on the scene per second.
  double reaction_s = 0.2;          ///< From the glance to an estimate the hand can use.
  double size_error_sd = 0.05;      ///< A bolt's height, relative, per part, held for the trial.
  unsigned seed = 1;
};

/// A part's reference point as an image shows it (true geometry: the rendering's content).
struct ImageItem {
  int part_id = -1;  ///< A bolt id or the fixture's id.
  Eigen::Vector3d p_camera_m = Eigen::Vector3d::Zero();
  double height_m = 0;  ///< A bolt: from its lower end to its top (the image shows its size).
};

/// One left image: when the camera took it, when the monitor shows it, and what it shows.
struct ImageContent {
  double capture_s = 0;
  double display_s = 0;  ///< capture_s plus the video's delay.
  std::vector<ImageItem> items;
};

/// What one glance made of an image, usable from `known_s`.
struct Percept {
  double capture_s = 0, known_s = 0;
  std::map<int, Eigen::Vector3d> p_camera_m;  ///< Estimated reference points, by part id.
  std::map<int, double> height_m;             ///< Estimated bolt heights, by part id.
};

class OperatorEyes {
 public:
  explicit OperatorEyes(const EyesConfig& config);

  /// The monitor gets an image (images arrive in display order).
  void show(ImageContent image);
  /// Advances to t_s: takes a glance when one is due; true when a new percept became known.
  bool update(double t_s);
  /// The newest percept whose reaction time has passed, or nullptr before the first.
  const Percept* latest() const { return latest_known_ ? &*latest_known_ : nullptr; }
  /// The trial's depth bias of a part [m] along the ray (for evaluation and tests).
  double depth_bias_m(int part_id);

 private:
  Percept glance(const ImageContent& image);

  EyesConfig config_;
  std::mt19937 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
  std::deque<ImageContent> monitor_;
  std::deque<Percept> pending_;
  std::optional<Percept> latest_known_;
  std::map<int, double> bias_, size_error_;
  double next_glance_s_ = 0;
};

/// What the left image of the world shows now: the bolts' head-top centres and the fixture's top
/// centre that project inside the image with a margin and that no other visible geometry hides
/// (a ray from the camera). Display time = now + video_delay_s.
ImageContent what_the_left_image_shows(const SimWorld& world, const StereoRigSpec& rig, double t_s,
                                       double video_delay_s);

}  // namespace vfix::sim
