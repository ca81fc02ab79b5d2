#pragma once
// A model of a person doing the paper's pick-and-place at the master, who knows the scene only
// through the left eye-in-hand image on a monitor (sim::OperatorEyes) and through the handle:
// - Seeing: estimates of the parts the image shows, with a person's errors, a few glances per
//   second, after a reaction time; a part out of view is remembered where it was last seen, in
//   the hand's own coordinates (proprioception carries it while the hand moves). The table's
//   grain (table marks) shows how the view moved between two looks.
// - Moving: minimum-jerk submovements whose duration follows Fitts' law, whose end point scatters
//   in proportion to the distance (signal-dependent noise); each move aims at the newest estimate
//   from a still view, and under delay it moves and waits: it judges only an image taken after the
//   tool settled. (No corrective loop at a stage's end: there the part is under the tool, out of view.)
// - Feeling: the hand holds the handle through its impedance (sim::SimHapticMaster); near where it
//   means to go it yields to a felt pull (trust: 0 resists, 1 follows), but pushes back against
//   the part of a pull that points back against the way it is going (yield_to_pull), and never
//   lets a pull take it farther from its goal than the yield radius.
// - Acting: closes the gripper when it believes the pads are around the head; a grasp that holds
//   nothing is opened, backed off from and tried again; it lowers the bolt where it believes the
//   hole is until it stops, lets go when it stopped deep enough to be in (InsertionJudgement), and
//   when it stopped on the rim lifts, shifts along a search spiral and tries again.
// It never reads a true position: the experiment hands it images (what_the_left_image_shows), the
// gripper's object flag and the handle. Figures and their sources: docs/teleop.md.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <optional>
#include <random>

#include "vfix/sim/operator.hpp"
#include "vfix/sim/operator_eyes.hpp"

namespace vfix::sim {

/// Raised whenever the model's behaviour changes: trial batches record it, so rows of one
/// revision are never resumed or compared as if they came from another.
constexpr int kHumanOperatorRevision = 5;

/// What a hand that means to move along `direction` (a unit vector, or zero when it holds still)
/// lets a felt `pull_N` [N] do to its aim: it follows trust x pull / grip stiffness, except for the
/// component of the pull back against its direction, which it pushes against (a stop in its way,
/// a barrier, a repulsion). Returns the wanted offset of the aim [m], in the pull's frame.
Eigen::Vector3d yield_to_pull(const Eigen::Vector3d& pull_N, const Eigen::Vector3d& direction, double trust,
                              double grip_stiffness_N_per_m);

/// What a person lowering a part into a blind hole makes of a felt stop. Before it has felt the
/// rim, it has only its eyes: the part is in when its end stopped more than half the hole's depth
/// below the rim it believes in. Once it has stopped on this hole's rim, its hand knows where that
/// was (proprioception: relative heights are far better than depth from a monitor), and a stop
/// more than half the hole's depth below that height means in. A stop judged "rim" is remembered;
/// the highest one is the rim (a stop on the hole's floor misjudged as the rim is corrected by
/// any later, higher one).
class InsertionJudgement {
 public:
  /// hole_depth_m: the hole's depth, which the person is told [m], > 0.
  explicit InsertionJudgement(double hole_depth_m);
  /// below_believed_rim_m: how far below the rim it believes in (from the image) the part's end
  /// was when it stopped [m]; stop_height_m: the hand's height then, as the tool's [m] (any
  /// fixed origin). Returns whether the part is in.
  bool in(double below_believed_rim_m, double stop_height_m) noexcept;
  bool felt_rim() const noexcept { return felt_rim_; }
  double rim_height_m() const noexcept { return rim_height_m_; }

 private:
  double half_depth_m_;
  bool felt_rim_ = false;
  double rim_height_m_ = 0;
};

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
  double lower_past_rim_m = 0.025;   ///< Lowering aims this far below the rim it believes in.
  double hole_depth_m = 0.02;        ///< The hole's depth, which the person is told.
  /// The fixture's height, which the person is told [m]; 0: not told. Told, it places the
  /// fixture along its line of sight where the block's top stands that high over the table the
  /// table marks show (a block's foot on the table is a far better depth cue than the monitor's
  /// depth alone).
  double fixture_height_m = 0;
  /// Step of the search spiral around the believed hole after a stop on the rim: the k-th try is
  /// shifted by step x sqrt(k) (a Vogel spiral: each try covers about pi step^2).
  double search_step_m = 0.0025;
  double blocked_force_N = 1.5;  ///< Extra push down (hand effort) at which lowering is blocked.
  double video_delay_s = 0;      ///< Each way: the image's delay and the command's (known to it).
  int max_corrections = 6;       ///< Fresh looks for a part that is not in view before it gives up.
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
  /// How its lowerings were judged: by a felt stop, by the look after an unfelt one, or taken as
  /// in because that look showed no part or table mark to compare (for reading a trial; no behaviour).
  struct LoweringsJudged {
    int by_feel = 0, by_look = 0, nothing_in_view = 0;
  };
  const LoweringsJudged& lowerings_judged() const { return lowerings_judged_; }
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
  /// Where the eyes put an item of a look whose image was taken with the hand at `hand`.
  Eigen::Vector3d goal_hand_of(const ImageItem& seen, const Eigen::Vector3d& hand) const;
  Eigen::Vector3d hand_at(double t) const;
  /// A hand displacement that moves the tool by `d_base` [m].
  Eigen::Vector3d hand_delta(const Eigen::Vector3d& d_base) const;
  /// The hand position that puts the tool at `offset_base` from part `id` as it believes it.
  Eigen::Vector3d hand_goal(int id, const Eigen::Vector3d& offset_base) const;
  void submove(const Eigen::Vector3d& to, double t, double tolerance_m, sim::SimHapticMaster& master,
               bool with_noise = true, double min_duration_s = 0);
  void update_yield(double t, bool allowed, sim::SimHapticMaster& master);
  /// The hand's height as the tool's [m]: what proprioception tells of a stop.
  double tool_height_of(const Eigen::Vector3d& hand) const;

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
  /// Everything the newest still look showed (parts and table marks) where the eyes put it, in the
  /// hand's frame: what a later look is compared with to see how the view moved.
  SmallList<Belief, kMaxImageItems> still_view_;
  /// The table's height as the tool's [m] (median of the newest still look's marks), NaN before.
  double table_tool_height_m_ = NAN;

  Stage stage_ = Stage::kRest;
  double stage_t0_ = 0, move_end_s_ = 0;
  int corrections_ = 0, target_ = -1, fixture_id_ = -1, grasp_attempts_ = 0, place_attempts_ = 0;
  bool gave_up_ = false;
  Eigen::Vector3d aim_ = Eigen::Vector3d::Zero();             ///< Where the current submovement ends.
  Eigen::Vector3d move_direction_ = Eigen::Vector3d::Zero();  ///< Of the current submovement (unit, hand frame).
  Eigen::Vector3d stage_goal_ = Eigen::Vector3d::Zero();      ///< Hand goal of the current stage.
  Eigen::Vector3d search_offset_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d load_baseline_ = Eigen::Vector3d::Zero(), yield_ = Eigen::Vector3d::Zero();
  double effort_baseline_ = 0, blocked_since_ = -1, stopped_below_rim_m_ = 0, stop_height_m_ = 0;
  /// The beliefs when the lowering began, and the rim then (hand frame): what a look after an
  /// unfelt lowering is compared with.
  SmallList<Belief, kMaxSeenParts> beliefs_before_lower_;
  SmallList<Belief, kMaxImageItems> view_before_lower_;
  bool judge_lowering_by_eye_ = false;
  Eigen::Vector3d rim_before_lower_ = Eigen::Vector3d::Zero();
  /// How far the hand went on past where a look saw the tool stop [m, tool space]: 0 after a felt stop.
  double unseen_stop_m_ = 0;
  LoweringsJudged lowerings_judged_;
  bool baseline_set_ = false;
  InsertionJudgement insertion_;
};

}  // namespace vfix::sim
