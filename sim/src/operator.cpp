#include "vfix/sim/operator.hpp"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace vfix::sim {

using Eigen::Vector3d;

namespace {

// A hand holding the handle does not aim farther than this from the device's centre [m].
Vector3d within_reach(const Vector3d& aim) {
  constexpr double kReach = 0.12;
  const double n = aim.norm();
  return n > kReach ? Vector3d(aim * (kReach / n)) : aim;
}

}  // namespace

PickAndPlaceOperator::PickAndPlaceOperator(const sim::SimScene& scene, const teleop::MasterSlaveMapping& mapping,
                                           double position_scale, const PickAndPlaceConfig& config)
    : mapping_(mapping), scale_(position_scale), config_(config) {
  if (scene.bolts.empty()) throw std::invalid_argument("PickAndPlaceOperator: the scene has no bolt");
  if (!(position_scale > 0)) throw std::invalid_argument("PickAndPlaceOperator: position_scale must be > 0");
  std::mt19937 rng(config.seed * 2654435761u + 17);
  const sim::SimBolt& bolt = scene.bolts[std::uniform_int_distribution<std::size_t>(0, scene.bolts.size() - 1)(rng)];
  target_bolt_id_ = bolt.id;
  const Vector3d up = Vector3d::UnitZ();
  const Vector3d grasp = bolt.top_centre_base() - 0.5 * bolt.head_height_m * up;
  // Placing, the eyes steer the bolt's end into the hole.
  const Vector3d hole = scene.fixture.top_centre_base();
  const double end_below_tool = bolt.shank_length_m + 0.5 * bolt.head_height_m;
  const double h = config.approach_height_m;
  steps_ = {
      {Kind::kRest, Vector3d::Zero(), 0, config.rest_s, "resting"},
      {Kind::kMove, grasp + h * up, config.gross_tolerance_m, 0, "reaching over the bolt"},
      {Kind::kMove, grasp, config.grasp_tolerance_m, 1.0, "going down to the bolt"},
      {Kind::kClose, Vector3d::Zero(), 0, 0.4, "closing the gripper"},
      {Kind::kRest, Vector3d::Zero(), 0, 0.3, "holding"},
      {Kind::kMove, grasp + 0.06 * up, config.gross_tolerance_m, 1.0, "lifting the bolt"},
      {Kind::kMove, hole + 0.03 * up, config.place_tolerance_m, 0, "carrying it over the hole", true},
      {Kind::kMove, hole - 0.006 * up, 0.0015, 1.0, "lowering it into the hole", true},
      {Kind::kOpen, Vector3d::Zero(), 0, 0.3, "releasing"},
      {Kind::kRest, Vector3d::Zero(), 0, 0.4, "letting go"},
      {Kind::kMove, hole + (end_below_tool + h) * up, config.gross_tolerance_m, 1.0, "retreating"},
  };
}

const char* PickAndPlaceOperator::activity() const { return done() ? "done" : steps_[step_].what; }

Vector3d PickAndPlaceOperator::error(const Step& s, const OperatorView& view) const {
  const bool bolt = s.aim_bolt && view.grasped_bolt == target_bolt_id_;
  return s.p_target_base - (bolt ? view.p_held_bolt_end_base : view.p_tool_base);
}

void PickAndPlaceOperator::begin_step(const OperatorView& view, sim::SimHapticMaster& master) {
  step_t0_ = view.t_s;
  corrections_ = 0;
  const Step& s = steps_[step_];
  if (s.kind != Kind::kMove) return;
  const Vector3d error = this->error(s, view);
  const double duration = s.duration_s > 0 ? s.duration_s : 0.8 + 6.0 * error.norm();
  const Vector3d to = within_reach(hand_aim_ + mapping_.to_master(error) / scale_);
  master.reach({hand_aim_, to, view.t_s, duration});
  hand_aim_ = to;
  reach_end_ = view.t_s + duration + config_.settle_s;
}

void PickAndPlaceOperator::act(const OperatorView& view, sim::SimHapticMaster& master) {
  if (done()) return;
  if (!started_) {
    started_ = true;
    hand_aim_ = master.read().p_master_handle_m;
    begin_step(view, master);
  }
  const Step& s = steps_[step_];
  const double in_step = view.t_s - step_t0_;
  bool finished = false;
  switch (s.kind) {
    case Kind::kRest: finished = in_step >= s.duration_s; break;
    case Kind::kClose:
    case Kind::kOpen: {
      const double a = std::clamp(in_step / s.duration_s, 0.0, 1.0);
      master.set_gripper(s.kind == Kind::kClose ? a : 1.0 - a);
      if (s.kind == Kind::kClose && grasp_s_ < 0) grasp_s_ = view.t_s;
      if (s.kind == Kind::kOpen && release_s_ < 0) release_s_ = view.t_s;
      finished = a >= 1.0;
      break;
    }
    case Kind::kMove: {
      if (view.t_s < reach_end_) break;
      const Vector3d error = this->error(s, view);
      if (error.norm() <= s.tolerance_m || corrections_ >= config_.max_corrections) {
        finished = true;
        break;
      }
      const Vector3d to = within_reach(hand_aim_ + mapping_.to_master(error) / scale_);
      master.reach({hand_aim_, to, view.t_s, config_.correction_s});
      hand_aim_ = to;
      reach_end_ = view.t_s + config_.correction_s + config_.settle_s;
      ++corrections_;
      break;
    }
  }
  if (finished) {
    ++step_;
    if (!done()) begin_step(view, master);
  }
}

TrajectoryOperator::TrajectoryOperator(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the operator trajectory");
  std::string line;
  if (!std::getline(in, line) || line.rfind("t,x,y,z,gripper", 0) != 0) {
    throw std::runtime_error(path + ":1: expected the header t,x,y,z,gripper");
  }
  int number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    std::stringstream ss(line);
    Row r{};
    char c1 = 0, c2 = 0, c3 = 0, c4 = 0;
    ss >> r.t >> c1 >> r.p_master_handle_m.x() >> c2 >> r.p_master_handle_m.y() >> c3 >> r.p_master_handle_m.z() >>
        c4 >> r.gripper;
    if (!ss || c1 != ',' || c2 != ',' || c3 != ',' || c4 != ',') {
      throw std::runtime_error(path + ":" + std::to_string(number) + ": expected five numbers t,x,y,z,gripper");
    }
    if (!rows_.empty() && !(r.t > rows_.back().t)) {
      throw std::runtime_error(path + ":" + std::to_string(number) + ": t must increase");
    }
    if (!(r.gripper >= 0 && r.gripper <= 1))
      throw std::runtime_error(path + ":" + std::to_string(number) + ": gripper must be 0..1");
    if (!r.p_master_handle_m.allFinite())
      throw std::runtime_error(path + ":" + std::to_string(number) + ": position not finite");
    rows_.push_back(r);
  }
  if (rows_.empty()) throw std::runtime_error(path + ": no rows after the header");
}

void TrajectoryOperator::act(const OperatorView& view, sim::SimHapticMaster& master) {
  const double t = view.t_s;
  while (next_ < rows_.size() && rows_[next_].t <= t) ++next_;
  Vector3d p;
  double g;
  if (next_ == 0) {
    p = rows_.front().p_master_handle_m;
    g = rows_.front().gripper;
  } else if (next_ >= rows_.size()) {
    p = rows_.back().p_master_handle_m;
    g = rows_.back().gripper;
    done_ = true;
  } else {
    const Row& a = rows_[next_ - 1];
    const Row& b = rows_[next_];
    const double s = (t - a.t) / (b.t - a.t);
    p = a.p_master_handle_m + s * (b.p_master_handle_m - a.p_master_handle_m);
    g = a.gripper + s * (b.gripper - a.gripper);
  }
  master.reach({p, p, t, 1e-3});
  master.set_gripper(g);
}

}  // namespace vfix::sim
