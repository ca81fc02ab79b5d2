#pragma once
// Simulated operators for the teleoperation experiment. They hold the SimHapticMaster's handle
// (its hand: reaches, tremor and noise live in sim::SimHapticMaster) and see the scene as a
// person at the workcell does: the tool and the parts where they really are (ground truth: the
// operator is part of the simulated world, not of vfix).

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/operator_eyes.hpp"
#include "vfix/sim/scene.hpp"
#include "vfix/teleop/mapping.hpp"

namespace vfix::sim {

/// What the oracle operator is told each millisecond (true positions); the human model reads only
/// `t_s` and whether the gripper reports an object.
struct OperatorView {
  double t_s = 0;
  Eigen::Vector3d p_tool_base = Eigen::Vector3d::Zero();           ///< The tool centre point.
  int grasped_bolt = -1;                                           ///< What the gripper holds (seen).
  Eigen::Vector3d p_held_bolt_end_base = Eigen::Vector3d::Zero();  ///< The held bolt's lower end (valid while held).
};

class Operator {
 public:
  virtual ~Operator() = default;
  /// A left image reaches the operator's monitor (operators that watch it use it).
  virtual void show(const ImageContent& /*image*/) {}
  /// Moves the hand and the gripper for this millisecond.
  virtual void act(const OperatorView& view, sim::SimHapticMaster& master) = 0;
  /// The task is over (the operator lets go and rests).
  virtual bool done() const = 0;
  /// A short description of what it is doing, for progress output.
  virtual const char* activity() const = 0;
  /// The bolt it means to move (-1: none chosen yet, or a recorded trajectory).
  virtual int target_bolt_id() const { return -1; }
};

/// The paper's pick-and-place: pick one bolt (drawn at random from the seed), carry it to the
/// fixture and release it into the hole. Gross moves are minimum-jerk reaches planned through
/// the operator's learned sense of the mapping (the camera view and the scale); each ends with
/// small corrective reaches until the tool is within tolerance of where the eyes want it, as a
/// person closes the loop visually. Nothing in vfix knows the choice of bolt.
struct PickAndPlaceConfig {
  unsigned seed = 1;
  double rest_s = 0.5;                ///< Before the first move.
  double approach_height_m = 0.05;    ///< Above the grasp point, and above the hole.
  double grasp_tolerance_m = 0.0015;  ///< How close the eyes want the tool before closing.
  double place_tolerance_m = 0.0012;  ///< ...and above the hole before going down.
  double gross_tolerance_m = 0.004;
  double correction_s = 0.3;  ///< Duration of a corrective reach.
  /// Time to watch the tool settle after a reach before judging it (move and wait: under a
  /// delay, a person waits for the round trip).
  double settle_s = 0.1;
  int max_corrections = 12;
};

class PickAndPlaceOperator final : public Operator {
 public:
  PickAndPlaceOperator(const sim::SimScene& scene, const teleop::MasterSlaveMapping& mapping, double position_scale,
                       const PickAndPlaceConfig& config);
  void act(const OperatorView& view, sim::SimHapticMaster& master) override;
  bool done() const override { return step_ >= steps_.size(); }
  const char* activity() const override;

  int target_bolt_id() const override { return target_bolt_id_; }
  /// When the gripper closed on the bolt and when it opened over the hole [s] (-1 before).
  double grasp_command_s() const { return grasp_s_; }
  double release_command_s() const { return release_s_; }

 private:
  enum class Kind { kRest, kMove, kClose, kOpen };
  struct Step {
    Kind kind;
    Eigen::Vector3d p_target_base;  ///< kMove: where the tool (or the held bolt's end) should get to.
    double tolerance_m;
    double duration_s;
    const char* what;
    bool aim_bolt = false;  ///< Steer the held bolt's lower end, not the tool, to the target.
  };
  Eigen::Vector3d error(const Step& s, const OperatorView& view) const;
  void begin_step(const OperatorView& view, sim::SimHapticMaster& master);

  const teleop::MasterSlaveMapping& mapping_;
  double scale_;
  PickAndPlaceConfig config_;
  std::vector<Step> steps_;
  std::size_t step_ = 0;
  bool started_ = false;
  double step_t0_ = 0, reach_end_ = 0;
  int corrections_ = 0;
  Eigen::Vector3d hand_aim_ = Eigen::Vector3d::Zero();
  int target_bolt_id_ = -1;
  double grasp_s_ = -1, release_s_ = -1;
};

/// A recorded or hand-written operator: the hand's desired position in master coordinates and
/// the gripper command over time, from a CSV file with header `t,x,y,z,gripper` (s, m, 0..1),
/// linearly interpolated; the hand follows it through its spring-damper.
class TrajectoryOperator final : public Operator {
 public:
  /// Throws std::runtime_error naming the file and line on a bad file.
  explicit TrajectoryOperator(const std::string& csv_path);
  void act(const OperatorView& view, sim::SimHapticMaster& master) override;
  bool done() const override { return done_; }
  const char* activity() const override { return "following the recorded trajectory"; }
  double duration_s() const { return rows_.back().t; }

 private:
  struct Row {
    double t;
    Eigen::Vector3d p_master_handle_m;
    double gripper;
  };
  std::vector<Row> rows_;
  std::size_t next_ = 0;
  bool done_ = false;
};

}  // namespace vfix::sim
