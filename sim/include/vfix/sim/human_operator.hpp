#pragma once
// A model of a person doing the paper's pick-and-place at the master, who knows the scene only
// through the left eye-in-hand image on a monitor (sim::OperatorEyes) and through the handle:
// - Seeing: estimates of the parts the image shows, with a person's errors, a few glances per
//   second, after a reaction time; a part out of view is remembered where it was last seen, in
//   the hand's own coordinates (proprioception carries it while the hand moves).
// - Moving: minimum-jerk submovements whose duration follows Fitts' law, whose end point scatters
//   in proportion to the distance (signal-dependent noise); each move aims at the newest estimate
//   from a still view, and under delay it moves and waits: it judges only an image taken after the
//   tool settled. (No corrective loop at a stage's end: there the part is under the tool, out of view.)
// - Feeling: the hand holds the handle through its impedance (sim::SimHapticMaster); near where it
//   means to go it yields to a pull towards its goal (trust: 0 resists, 1 follows) and pushes back
//   against a pull away from it.
// - Acting: closes the gripper when it believes the pads are around the head; a grasp that holds
//   nothing is opened, backed off from and tried again; it lowers the bolt where it believes the
//   hole is until it stops, lets go when it stopped deep enough to be in, and when it stopped on
//   the rim lifts, shifts and tries again.
// It never reads a true position: the experiment hands it images (what_the_left_image_shows), the
// gripper's object flag and the handle. Figures and their sources: docs/teleop.md.

#include <Eigen/Core>
#include <array>
#include <optional>
#include <random>

#include "vfix/sim/operator.hpp"
#include "vfix/sim/operator_eyes.hpp"

namespace vfix::sim {

struct HumanOperatorConfig {
  unsigned seed = 1;
  EyesConfig eyes;
  double trust = 0.7;            ///< How far the hand lets a pull towards its goal take it (0..1).
  double yield_radius_m = 0.02;  ///< Tool distance from the believed goal within which it yields.
  double fitts_a_s = 0.25;       ///< Fitts' law MT = a + b log2(2 D / W) (D, W at the tool).
  double fitts_b_s_per_bit = 0.15;
  double endpoint_spread = 0.04;  ///< End-point SD of a submovement per metre moved (each axis).
  double rest_s = 0.5;
  double approach_height_m = 0.05;   ///< Above the head before going down, tool frame.
  double view_back_m = 0.14;         ///< How far behind a part the tool goes to have it in view.
  double gross_tolerance_m = 0.004;  ///< Fitts' target width W of a gross move (at the tool).
  double fine_tolerance_m = 0.0015;  ///< ...and of the moves before closing or lowering.
  double pads_below_top_m = 0.003;   ///< Where it aims the pads: this far below the head's top.
  double lower_past_rim_m = 0.025;   ///< Lowering aims this far below the rim it believes in...
  double in_depth_m = 0.006;         ///< ...and a stop this far below it means the bolt is in.
  double blocked_force_N = 1.5;      ///< Extra push down (hand effort) at which lowering is blocked.
  double video_delay_s = 0;          ///< Each way: the image's delay and the command's (known to it).
  int max_corrections = 6;           ///< Fresh looks for a part that is not in view before it gives up.
  int max_grasp_attempts = 4;
  int max_place_attempts = 9;
};

class HumanOperator final : public Operator {
 public:
  /// mapping, position_scale and T_camera_tool are what the person has learned of the set-up
  /// (handle to tool, and where the gripper is relative to the image); R_base_camera is the
  /// orientation the mapping aligns the view to.
  HumanOperator(const teleop::MasterSlaveMapping& mapping, double position_scale, const Eigen::Matrix3d& R_base_camera,
                const Eigen::Vector3d& p_camera_tool_m, const HumanOperatorConfig& config);

  void show(const ImageContent& image) override { eyes_.show(image); }
  void act(const OperatorView& view, sim::SimHapticMaster& master) override;
  bool done() const override { return stage_ == Stage::kDone; }
  const char* activity() const override;

  /// The bolt it chose (among those it saw first), -1 before it chose.
  int target_bolt_id() const override { return target_; }
  int grasp_attempts() const { return grasp_attempts_; }
  int place_attempts() const { return place_attempts_; }
  bool gave_up() const { return gave_up_; }
  /// Where it believes a part's reference point is, as a tool set-point in the base frame [m]
  /// (for evaluation), or nothing if it never saw it.
  std::optional<Eigen::Vector3d> believed_base(int part_id) const;
  OperatorEyes& eyes() { return eyes_; }

 private:
  enum class Stage {
    kRest,
    kViewBolt,
    kOverBolt,
    kDownToBolt,
    kClose,
    kCheckGrasp,
    kOpenFailed,
    kLift,
    kViewHole,
    kOverHole,
    kLower,
    kLiftBlocked,
    kOpen,
    kLetGo,
    kRetreat,
    kDone
  };
  void enter(Stage s, double t, sim::SimHapticMaster& master);
  void take_percept();
  Eigen::Vector3d hand_at(double t) const;
  /// A hand displacement that moves the tool by `d_base` [m].
  Eigen::Vector3d hand_delta(const Eigen::Vector3d& d_base) const;
  /// The hand position that puts the tool at `offset_base` from part `id` as it believes it.
  Eigen::Vector3d hand_goal(int id, const Eigen::Vector3d& offset_base) const;
  void submove(const Eigen::Vector3d& to, double t, double tolerance_m, sim::SimHapticMaster& master,
               bool with_noise = true, double min_duration_s = 0);
  void update_yield(double t, bool allowed, sim::SimHapticMaster& master);

  const teleop::MasterSlaveMapping& mapping_;
  double scale_;
  Eigen::Matrix3d R_base_camera_;
  Eigen::Vector3d p_camera_tool_;
  HumanOperatorConfig config_;
  OperatorEyes eyes_;
  std::mt19937 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};

  // Proprioception: the handle over the last 4 s.
  std::array<Eigen::Vector3d, 4096> handle_history_{};
  std::int64_t samples_ = 0;
  double t_first_ = 0;

  /// What it believes of a part it has seen.
  struct Belief {
    int part_id = -1;
    Eigen::Vector3d goal_hand = Eigen::Vector3d::Zero();  ///< Hand position that puts the tool on it.
    double height_m = 0;                                  ///< Believed bolt height (0: the fixture).
  };
  const Belief* belief(int id) const noexcept;
  /// The believed distance from the tool to the held bolt's lower end.
  double end_below_tool_m() const noexcept;
  SmallList<Belief, kMaxSeenParts> beliefs_;

  Stage stage_ = Stage::kRest;
  double stage_t0_ = 0, move_end_s_ = 0;
  int corrections_ = 0, target_ = -1, fixture_id_ = -1, grasp_attempts_ = 0, place_attempts_ = 0;
  bool gave_up_ = false;
  Eigen::Vector3d aim_ = Eigen::Vector3d::Zero();         ///< Where the current submovement ends.
  Eigen::Vector3d stage_goal_ = Eigen::Vector3d::Zero();  ///< Hand goal of the current stage.
  Eigen::Vector3d search_offset_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d load_baseline_ = Eigen::Vector3d::Zero(), yield_ = Eigen::Vector3d::Zero();
  double effort_baseline_ = 0, blocked_since_ = -1, stopped_below_rim_m_ = 0;
  bool baseline_set_ = false;
};

}  // namespace vfix::sim
