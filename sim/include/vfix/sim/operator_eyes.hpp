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
// Besides the parts, the image shows the table: spots of its grain a person can fix on (table
// marks), estimated with the same errors. They are no goal; they tell the eyes how the view moved.
// Sources for the figures: docs/teleop.md, "The human operator model".
// Storage is fixed (no allocation after construction): the simulated session may step this model
// in the 1 kHz loop's thread.

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <random>

namespace vfix::sim {

class SimWorld;
struct StereoRigSpec;

/// A list of at most N values in place (what a scene can hold: a few parts); push_back beyond N
/// is ignored and counted.
template <class T, std::size_t N>
class SmallList {
 public:
  void push_back(const T& v) noexcept {
    if (size_ < N)
      items_[size_++] = v;
    else
      ++dropped_;
  }
  std::size_t size() const noexcept { return size_; }
  bool empty() const noexcept { return size_ == 0; }
  std::size_t dropped() const noexcept { return dropped_; }
  static constexpr std::size_t capacity() noexcept { return N; }
  void clear() noexcept { size_ = 0; }
  T& operator[](std::size_t i) noexcept { return items_[i]; }
  const T& operator[](std::size_t i) const noexcept { return items_[i]; }
  T* begin() noexcept { return items_.data(); }
  T* end() noexcept { return items_.data() + size_; }
  const T* begin() const noexcept { return items_.data(); }
  const T* end() const noexcept { return items_.data() + size_; }

 private:
  std::array<T, N> items_{};
  std::size_t size_ = 0, dropped_ = 0;
};

/// An engine for one stream of a trial's draws: the trial's seed and the stream's tag mixed by
/// std::seed_seq, so neighbouring seeds start far apart (a seed of an affine form does not).
inline std::mt19937 seeded_engine(unsigned seed, unsigned stream) {
  std::seed_seq mixed{seed, stream};
  return std::mt19937(mixed);
}

constexpr std::size_t kMaxSeenParts = 24;
/// Table marks one image shows at most (those nearest the image's centre): enough that a view
/// from the hole's framing distance and one from over the hole share many.
constexpr std::size_t kMaxTableMarks = 64;
constexpr std::size_t kMaxImageItems = kMaxSeenParts + kMaxTableMarks;

struct EyesConfig {
  double lateral_sd_rad = 0.0025;   ///< Across the image: 1 mm at 0.4 m.
  double depth_bias_sd_m = 0.006;   ///< Along the ray, per part, held for the whole trial.
  double depth_noise_sd_m = 0.002;  ///< Along the ray, per glance.
  double glance_hz = 3.0;           ///< Fixations on the scene per second.
  double reaction_s = 0.2;          ///< From the glance to an estimate the hand can use.
  double size_error_sd = 0.05;      ///< A bolt's height, relative, per part, held for the trial.
  unsigned seed = 1;
};

/// A part's reference point, or a table mark, as an image shows it (true geometry: the
/// rendering's content).
struct ImageItem {
  int part_id = -1;  ///< A bolt id, the fixture's id, or a table mark's id (table_mark).
  Eigen::Vector3d p_camera_m = Eigen::Vector3d::Zero();
  double height_m = 0;  ///< A bolt: from its lower end to its top (the image shows its size); 0 otherwise.
  bool table_mark = false;
};

/// One left image: when the camera took it, when the monitor shows it, and what it shows.
struct ImageContent {
  double capture_s = 0;
  double display_s = 0;  ///< capture_s plus the video's delay.
  SmallList<ImageItem, kMaxImageItems> items;
};

/// What one glance made of an image, usable from `known_s`: estimated reference points (and bolt
/// heights, 0 for the fixture), by part id.
struct Percept {
  double capture_s = 0, known_s = 0;
  SmallList<ImageItem, kMaxImageItems> parts;  ///< With the table marks it saw.
  /// The estimate of part `id`, or nullptr when this glance did not see it.
  const ImageItem* find(int id) const noexcept {
    for (const ImageItem& p : parts)
      if (p.part_id == id) return &p;
    return nullptr;
  }
};

class OperatorEyes {
 public:
  explicit OperatorEyes(const EyesConfig& config);

  /// The monitor gets an image (images arrive in display order).
  void show(const ImageContent& image);
  /// Advances to t_s: takes a glance when one is due; true when a new percept became known.
  bool update(double t_s);
  /// The newest percept whose reaction time has passed, or nullptr before the first.
  const Percept* latest() const { return has_latest_ ? &latest_ : nullptr; }
  /// The trial's depth bias of a part [m] along the ray (for evaluation and tests).
  double depth_bias_m(int part_id);

 private:
  struct PartErrors {
    int part_id = -1;
    double depth_bias_m = 0, size_error = 0;
  };
  void glance(const ImageContent& image, Percept* out);
  PartErrors& errors_of(int part_id);
  /// A table mark's errors: drawn from its id (too many marks pass through a trial to store).
  PartErrors errors_of_mark(int mark_id) const noexcept;

  EyesConfig config_;
  std::mt19937 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
  // The monitor: the image on screen and those the video delay holds back (a ring).
  std::array<ImageContent, 64> monitor_{};
  std::size_t monitor_first_ = 0, monitor_count_ = 0;
  // Glances taken, known after the reaction time (a ring: a few per reaction time).
  std::array<Percept, 16> pending_{};
  std::size_t pending_first_ = 0, pending_count_ = 0;
  Percept latest_;
  bool has_latest_ = false;
  SmallList<PartErrors, 2 * kMaxSeenParts> errors_;
  PartErrors overflow_;
  double next_glance_s_ = 0;
};

/// Spacing of the table marks [m]: one spot of the table's grain per cell of this grid, at a
/// place within the cell drawn from the table's texture seed.
constexpr double kTableMarkSpacingM = 0.04;

/// What the left image of the world shows now: the bolts' head-top centres and the fixture's top
/// centre that project inside the image with a margin and that no other visible geometry hides
/// (a ray from the camera), and the table marks nearest the image's centre that nothing hides.
/// Display time = now + video_delay_s.
ImageContent what_the_left_image_shows(const SimWorld& world, const StereoRigSpec& rig, double t_s,
                                       double video_delay_s);

}  // namespace vfix::sim
