#include "vfix/sim/human_operator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vfix::sim {

using Eigen::Vector3d;

namespace {

const Vector3d kUp = Vector3d::UnitZ();
constexpr double kDt = 0.001;
// A view the eyes judge: the hand held still over this window before the image was taken.
constexpr double kStillWindowS = 0.15;
constexpr double kStillHandM = 0.0003;
// How long the hand waits after a blind move (the part out of view) before it goes on.
constexpr double kBlindSettleS = 0.25;
// The grip's stiffness: a pull of F displaces a yielding hand by F / k (SimMasterConfig's).
constexpr double kHandStiffness = 300.0;
// A line of sight less steep than this (its sine below the horizontal; about 17 degrees) would
// carry a height correction far across the table: such a part is mended straight up instead.
constexpr double kShallowestSightToSlideAlong = 0.3;

}  // namespace

Vector3d yield_to_pull(const Vector3d& pull_N, const Vector3d& direction, double trust, double grip_stiffness_N_per_m) {
  Vector3d followed = pull_N;
  const double back = pull_N.dot(direction);
  if (back < 0) followed -= back * direction;
  return trust * followed / grip_stiffness_N_per_m;
}

InsertionJudgement::InsertionJudgement(double hole_depth_m) : half_depth_m_(0.5 * hole_depth_m) {
  if (!(hole_depth_m > 0 && std::isfinite(hole_depth_m)))
    throw std::invalid_argument("InsertionJudgement: the hole's depth must be > 0 m");
}

bool InsertionJudgement::in(double below_believed_rim_m, double stop_height_m) noexcept {
  const bool in = felt_rim_ ? rim_height_m_ - stop_height_m > half_depth_m_ : below_believed_rim_m > half_depth_m_;
  if (!in) {
    rim_height_m_ = felt_rim_ ? std::max(rim_height_m_, stop_height_m) : stop_height_m;
    felt_rim_ = true;
  }
  return in;
}

HumanOperator::HumanOperator(const teleop::MasterSlaveMapping& mapping, double position_scale,
                             const Eigen::Matrix3d& R_base_camera, const Vector3d& p_camera_tool_m,
                             const HumanOperatorConfig& config)
    : mapping_(mapping),
      scale_(position_scale),
      R_base_camera_(R_base_camera),
      p_camera_tool_(p_camera_tool_m),
      config_(config),
      eyes_(config.eyes),
      rng_(seeded_engine(config.seed, 0x68616e64u)),  // 'hand'
      insertion_(config.hole_depth_m) {
  if (!(position_scale > 0)) throw std::invalid_argument("HumanOperator: position_scale must be > 0");
  if (!(config.trust >= 0 && config.trust <= 1)) throw std::invalid_argument("HumanOperator: trust must be in [0, 1]");
  if (!(config.fitts_a_s >= 0 && config.fitts_b_s_per_bit >= 0 && config.endpoint_spread >= 0 &&
        config.video_delay_s >= 0 && config.search_step_m >= 0)) {
    throw std::invalid_argument("HumanOperator: Fitts constants, end-point spread, delay and search step must be >= 0");
  }
}

const char* HumanOperator::activity() const {
  switch (stage_) {
    case Stage::kRest: return "looking at the scene";
    case Stage::kViewBolt: return "bringing the bolt into view";
    case Stage::kOverBolt: return "reaching over the bolt";
    case Stage::kDownToBolt: return "going down to the bolt";
    case Stage::kClose: return "closing the gripper";
    case Stage::kCheckGrasp: return "checking the grasp";
    case Stage::kOpenFailed: return "opening a grasp that holds nothing";
    case Stage::kLift: return "lifting the bolt";
    case Stage::kViewHole: return "bringing the hole into view";
    case Stage::kOverHole: return "carrying it over the hole";
    case Stage::kLower: return "lowering it into the hole";
    case Stage::kLiftBlocked: return "lifting off a blocked insertion";
    case Stage::kOpen: return "releasing";
    case Stage::kLetGo: return "letting go";
    case Stage::kRetreat: return "retreating";
    case Stage::kDone: return "done";
  }
  return "?";
}

Vector3d HumanOperator::hand_at(double t) const {
  if (samples_ == 0) return Vector3d::Zero();
  const auto n = static_cast<std::int64_t>(handle_history_.size());
  std::int64_t k = static_cast<std::int64_t>(std::lround((t - t_first_) / kDt));
  k = std::clamp(k, std::max<std::int64_t>(0, samples_ - n), samples_ - 1);
  return handle_history_[static_cast<std::size_t>(k % n)];
}

Vector3d HumanOperator::hand_delta(const Vector3d& d_base) const { return mapping_.to_master(d_base) / scale_; }

double HumanOperator::tool_height_of(const Vector3d& hand) const { return mapping_.to_base(hand).z() * scale_; }

Vector3d HumanOperator::hand_goal(int id, const Vector3d& offset_base) const {
  const Belief* b = belief(id);
  return (b ? b->goal_hand : aim_) + hand_delta(offset_base);
}

const HumanOperator::Belief* HumanOperator::belief(int id) const noexcept {
  for (const Belief& b : beliefs_)
    if (b.part_id == id) return &b;
  return nullptr;
}

double HumanOperator::end_below_tool_m() const noexcept {
  const Belief* b = belief(target_);
  return (b && b->height_m > 0 ? b->height_m : 0.05) - config_.pads_below_top_m;
}

std::optional<Vector3d> HumanOperator::believed_base(int id) const {
  const Belief* b = belief(id);
  if (!b) return std::nullopt;
  return mapping_.tool_position(b->goal_hand);
}

Vector3d HumanOperator::goal_hand_of(const ImageItem& seen, const Vector3d& hand) const {
  return hand + hand_delta(R_base_camera_ * (seen.p_camera_m - p_camera_tool_));
}

void HumanOperator::take_percept() {
  const Percept* p = eyes_.latest();
  if (!p) return;
  // The image shows the tool where the commands of one delay earlier put it: the hand then.
  const double anchor = p->capture_s - config_.video_delay_s;
  const Vector3d hand = hand_at(anchor);
  if ((hand - hand_at(anchor - kStillWindowS)).norm() > kStillHandM) return;  // a moving view is not judged
  still_view_.clear();
  std::array<double, kMaxImageItems> mark_heights{};
  std::size_t marks = 0;
  for (const ImageItem& seen : p->parts) {
    Belief b;
    b.part_id = seen.part_id;
    b.goal_hand = goal_hand_of(seen, hand);
    still_view_.push_back(b);
    if (seen.table_mark) mark_heights[marks++] = tool_height_of(b.goal_hand);
  }
  if (marks >= 3) {
    std::nth_element(mark_heights.begin(), mark_heights.begin() + marks / 2, mark_heights.begin() + marks);
    table_tool_height_m_ = mark_heights[marks / 2];
  }
  for (const ImageItem& seen : p->parts) {
    if (seen.table_mark) continue;
    Belief b;
    b.part_id = seen.part_id;
    b.goal_hand = goal_hand_of(seen, hand);
    b.height_m = seen.height_m;
    // A part stands on the table: its top stands its height over the table it is seen on (a
    // bolt's as the image shows it, the block's as the person is told), and its distance comes
    // from there rather than from the monitor's depth (by at most 3 cm of height: beyond, the
    // marks mislead). Where it is in the image is not in doubt, so the estimate slides along the
    // line of sight to that height: a depth error seen slantwise is also an error across the table.
    const double stands = seen.height_m > 0 ? seen.height_m : config_.fixture_height_m;
    if (stands > 0 && std::isfinite(table_tool_height_m_)) {
      const double off = std::clamp(table_tool_height_m_ + stands - tool_height_of(b.goal_hand), -0.03, 0.03);
      const Vector3d sight_base = R_base_camera_ * seen.p_camera_m;
      const bool slanting_down = sight_base.z() < -kShallowestSightToSlideAlong * sight_base.norm();
      b.goal_hand += hand_delta(slanting_down ? Vector3d(sight_base * (off / sight_base.z())) : Vector3d(off * kUp));
    }
    bool known = false;
    for (Belief& old : beliefs_) {
      if (old.part_id != b.part_id) continue;
      old = b;
      known = true;
    }
    if (!known) beliefs_.push_back(b);
  }
}

void HumanOperator::submove(const Vector3d& to, double t, double tolerance_m, sim::SimHapticMaster& master,
                            bool with_noise, double min_duration_s) {
  // The hand keeps where a pull took it: the next movement starts there.
  const Vector3d from = aim_ + yield_;
  yield_.setZero();
  master.set_yield(yield_);
  const double distance_tool = (to - from).norm() * scale_;
  const double bits = std::log2(std::max(1.0, distance_tool / std::max(1e-4, tolerance_m)));
  const double duration = std::max(min_duration_s, config_.fitts_a_s + config_.fitts_b_s_per_bit * bits);
  Vector3d end = to;
  if (with_noise) {
    const double sd = config_.endpoint_spread * (to - from).norm();
    end += sd * Vector3d(unit_(rng_), unit_(rng_), unit_(rng_));
  }
  master.reach({from, end, t, duration});
  if ((end - from).norm() > 1e-6) move_direction_ = (end - from).normalized();
  aim_ = end;
  move_end_s_ = t + duration;
}

void HumanOperator::update_yield(double t, bool allowed, sim::SimHapticMaster& master) {
  const Vector3d felt = master.applied_force();
  if (!baseline_set_) {
    load_baseline_ = felt;
    baseline_set_ = true;
  }
  if (!allowed) {
    // What the hand has got used to (the weight it carries, a steady pull): a slow average.
    load_baseline_ += (kDt / 3.0) * (felt - load_baseline_);
    return;
  }
  // Near means near the line it moves along towards its goal: going down to a part or into the
  // hole, how deep it gets is the contact's to say, not the eyes'.
  Vector3d off_line = stage_goal_ - hand_at(t);
  off_line -= off_line.dot(move_direction_) * move_direction_;
  Vector3d wanted = Vector3d::Zero();
  if (off_line.norm() * scale_ < config_.yield_radius_m)
    wanted = yield_to_pull(felt - load_baseline_, move_direction_, config_.trust, kHandStiffness);
  // It never lets a pull take it farther than the radius it trusts a pull within.
  const double most = config_.yield_radius_m / scale_;
  if (wanted.norm() > most) wanted *= most / wanted.norm();
  yield_ += (kDt / 0.15) * (wanted - yield_);
  master.set_yield(yield_);
}

void HumanOperator::enter(Stage s, double t, sim::SimHapticMaster& master) {
  stage_ = s;
  stage_t0_ = t;
  corrections_ = 0;
  blocked_since_ = -1;
  const double end_below_tool = end_below_tool_m();
  const int fixture = fixture_id_;
  // The point on a part's optical axis the camera frames it from: the part at the image centre.
  const Vector3d view_offset = R_base_camera_ * (p_camera_tool_ - Vector3d(0, 0, 0.3));
  switch (s) {
    case Stage::kViewBolt:
      stage_goal_ = hand_goal(target_, view_offset);
      submove(stage_goal_, t, config_.gross_tolerance_m, master);
      break;
    case Stage::kOverBolt:
      stage_goal_ = hand_goal(target_, (config_.approach_height_m - config_.pads_below_top_m) * kUp);
      submove(stage_goal_, t, config_.gross_tolerance_m, master);
      break;
    case Stage::kDownToBolt:
      stage_goal_ = hand_goal(target_, -config_.pads_below_top_m * kUp);
      submove(stage_goal_, t, config_.fine_tolerance_m, master, true, 0.8);  // the last centimetres, carefully
      break;
    case Stage::kClose: ++grasp_attempts_; break;
    case Stage::kLift:
      stage_goal_ = aim_ + yield_ + hand_delta(0.06 * kUp);
      submove(stage_goal_, t, config_.gross_tolerance_m, master, false);
      break;
    case Stage::kOpenFailed: break;
    case Stage::kViewHole:
      search_offset_.setZero();
      stage_goal_ = hand_goal(fixture, view_offset);
      submove(stage_goal_, t, config_.gross_tolerance_m, master);
      break;
    case Stage::kOverHole:
      stage_goal_ = hand_goal(fixture, (end_below_tool + 0.03) * kUp) + search_offset_;
      submove(stage_goal_, t, config_.fine_tolerance_m, master);
      break;
    case Stage::kLower: {
      // Down past the rim it believes in until the bolt stops (on the rim, or on the hole's floor).
      stage_goal_ = hand_goal(fixture, (end_below_tool - config_.lower_past_rim_m) * kUp) + search_offset_;
      ++place_attempts_;
      submove(stage_goal_, t, config_.fine_tolerance_m, master, false, 1.5);
      effort_baseline_ = -mapping_.to_base(master.hand_force()).z();
      beliefs_before_lower_ = beliefs_;
      view_before_lower_ = still_view_;
      judge_lowering_by_eye_ = true;
      rim_before_lower_ = hand_goal(fixture, end_below_tool * kUp) + search_offset_;
      unseen_stop_m_ = 0;
      break;
    }
    case Stage::kLiftBlocked: {
      // Search around the believed hole: each try a little farther out, turning by the golden
      // angle, also around a fresh look's estimate (the look refreshes the centre, the eyes'
      // bias stays: restarting at the centre would try the same spot again).
      const double k = place_attempts_;
      const double radius = config_.search_step_m * std::sqrt(k), angle = 2.39996 * k;
      search_offset_ = hand_delta(radius * Vector3d(std::cos(angle), std::sin(angle), 0));
      // Up from where the handle is: its aim lies past the rim, where the stop held it back.
      stage_goal_ = hand_at(t) + hand_delta((0.012 + unseen_stop_m_) * kUp);
      submove(stage_goal_, t, config_.gross_tolerance_m, master, false);
      break;
    }
    case Stage::kRetreat:
      stage_goal_ = aim_ + yield_ + hand_delta(0.06 * kUp);
      submove(stage_goal_, t, config_.gross_tolerance_m, master, false);
      break;
    default: break;
  }
}

void HumanOperator::act(const OperatorView& view, sim::SimHapticMaster& master) {
  const double t = view.t_s;
  const Vector3d handle = master.read().p_master_handle_m;
  if (samples_ == 0) {
    t_first_ = t;
    aim_ = handle;
    handle_history_.fill(handle);
  }
  handle_history_[static_cast<std::size_t>(samples_ % static_cast<std::int64_t>(handle_history_.size()))] = handle;
  ++samples_;
  if (eyes_.update(t)) take_percept();
  if (done()) return;

  const double in_stage = t - stage_t0_;
  const double settle = kBlindSettleS + 2 * config_.video_delay_s;
  const bool moved = t >= move_end_s_ + settle;
  const Percept* p = eyes_.latest();
  // An image taken after the hand came to rest at the end of its move.
  const bool fresh_look = p && p->capture_s - config_.video_delay_s >= move_end_s_ + kStillWindowS;
  const bool yielding = stage_ == Stage::kDownToBolt || stage_ == Stage::kLower || stage_ == Stage::kClose;
  update_yield(t, yielding, master);

  switch (stage_) {
    case Stage::kRest: {
      if (in_stage < config_.rest_s || !p) break;
      SmallList<int, kMaxSeenParts> bolts;
      for (const ImageItem& seen : p->parts) {
        if (seen.table_mark) continue;
        if (seen.height_m > 0)
          bolts.push_back(seen.part_id);
        else
          fixture_id_ = seen.part_id;
      }
      if (bolts.empty() || fixture_id_ < 0 || !belief(bolts[0])) break;
      target_ = bolts[std::uniform_int_distribution<std::size_t>(0, bolts.size() - 1)(rng_)];
      enter(Stage::kViewBolt, t, master);
      break;
    }
    case Stage::kViewBolt:
      if (!fresh_look) break;
      if (p->find(target_)) {
        enter(Stage::kOverBolt, t, master);
      } else if (++corrections_ > config_.max_corrections) {
        gave_up_ = true;
        stage_ = Stage::kDone;
      } else {
        move_end_s_ = t;  // look again
      }
      break;
    case Stage::kOverBolt:
      if (moved) enter(Stage::kDownToBolt, t, master);
      break;
    case Stage::kDownToBolt:
      if (moved) enter(Stage::kClose, t, master);
      break;
    case Stage::kClose: {
      const double a = std::clamp(in_stage / 0.4, 0.0, 1.0);
      master.set_gripper(a);
      if (in_stage >= 0.7) enter(Stage::kCheckGrasp, t, master);
      break;
    }
    case Stage::kCheckGrasp:
      if (view.grasped_bolt >= 0) {
        enter(Stage::kLift, t, master);
      } else {
        enter(Stage::kOpenFailed, t, master);
      }
      break;
    case Stage::kOpenFailed: {
      master.set_gripper(1.0 - std::clamp(in_stage / 0.3, 0.0, 1.0));
      if (in_stage < 0.4) break;
      if (grasp_attempts_ >= config_.max_grasp_attempts) {
        gave_up_ = true;
        enter(Stage::kRetreat, t, master);
      } else {
        enter(Stage::kViewBolt, t, master);
      }
      break;
    }
    case Stage::kLift:
      if (view.grasped_bolt < 0) {
        enter(Stage::kOpenFailed, t, master);
      } else if (moved) {
        enter(Stage::kViewHole, t, master);
      }
      break;
    case Stage::kViewHole:
      if (view.grasped_bolt < 0) {  // dropped on the way
        enter(Stage::kOpenFailed, t, master);
        break;
      }
      if (!fresh_look) break;
      if (p->find(fixture_id_) || ++corrections_ > config_.max_corrections) {
        enter(Stage::kOverHole, t, master);
      } else {
        move_end_s_ = t;
      }
      break;
    case Stage::kOverHole:
      if (moved) enter(Stage::kLower, t, master);
      break;
    case Stage::kLower: {
      const double push = -mapping_.to_base(master.hand_force()).z() - effort_baseline_;
      if (push > config_.blocked_force_N) {
        if (blocked_since_ < 0) {
          blocked_since_ = t;
          // How far down the hand believes the bolt's end was below the hole's rim when it stopped.
          // The stop felt now happened where the hand was a round trip ago (the command's way out,
          // the force's way back): a hand that knows the delay judges the depth from there, not
          // from where it has gone on to since.
          const Vector3d rim = hand_goal(fixture_id_, end_below_tool_m() * kUp) + search_offset_;
          const Vector3d hand_at_stop = hand_at(t - 2 * config_.video_delay_s);
          stopped_below_rim_m_ = -mapping_.to_base(hand_at_stop - rim).z() * scale_;
          stop_height_m_ = tool_height_of(hand_at_stop);
        }
      } else {
        blocked_since_ = -1;
      }
      bool judged = blocked_since_ >= 0 && t - blocked_since_ > 0.15;
      if (judged) ++lowerings_judged_.by_feel;
      if (!judged && moved && judge_lowering_by_eye_) {
        // Down to its aim and nothing felt: the look at the scene after the move says where the
        // tool stopped. The camera rides on the tool (the hole itself is under it, out of view),
        // so a tool that stopped short shows as a scene that came less close than the hand went
        // down: every part and every spot of the table in view seems to have sunk by the hand's
        // overshoot. Each one's depth bias is the same in both looks and drops out of that
        // difference; the glances' noise does not, and the median over all seen both times tames it.
        // This look is compared as it is, still or not: the hand pressing on a stop may creep.
        if (!fresh_look) break;
        std::array<double, kMaxImageItems> sank{};
        std::size_t n = 0;
        const Vector3d hand_then = hand_at(p->capture_s - config_.video_delay_s);
        for (const ImageItem& seen : p->parts) {
          if (seen.part_id == target_) continue;
          for (const Belief& before : view_before_lower_)
            if (before.part_id == seen.part_id)
              sank[n++] = -mapping_.to_base(goal_hand_of(seen, hand_then) - before.goal_hand).z() * scale_;
        }
        judge_lowering_by_eye_ = false;
        beliefs_ = beliefs_before_lower_;  // the parts did not move: the tool stopped
        if (n == 0) {
          ++lowerings_judged_.nothing_in_view;
          enter(Stage::kOpen, t, master);  // nothing in view to judge by: it takes the lowering as in
          break;
        }
        std::sort(sank.begin(), sank.begin() + n);
        const double median = n % 2 ? sank[n / 2] : 0.5 * (sank[n / 2 - 1] + sank[n / 2]);
        unseen_stop_m_ = std::max(0.0, median);
        const Vector3d hand = hand_at(t);
        stopped_below_rim_m_ = -mapping_.to_base(hand - rim_before_lower_).z() * scale_ - unseen_stop_m_;
        stop_height_m_ = tool_height_of(hand) + unseen_stop_m_;
        judged = true;
        ++lowerings_judged_.by_look;
      }
      if (judged) {
        if (insertion_.in(stopped_below_rim_m_, stop_height_m_)) {
          enter(Stage::kOpen, t, master);  // it went in and reached the floor
        } else if (place_attempts_ >= config_.max_place_attempts) {
          gave_up_ = true;
          stage_ = Stage::kDone;
        } else {
          enter(Stage::kLiftBlocked, t, master);
        }
      } else if (moved) {
        ++lowerings_judged_.nothing_in_view;
        enter(Stage::kOpen, t, master);  // all the way down without a stop, and no look to judge by
      }
      break;
    }
    case Stage::kLiftBlocked:
      if (!moved) break;
      if (place_attempts_ % 3 == 0)
        enter(Stage::kViewHole, t, master);
      else
        enter(Stage::kOverHole, t, master);
      break;
    case Stage::kOpen:
      master.set_gripper(1.0 - std::clamp(in_stage / 0.3, 0.0, 1.0));
      if (in_stage >= 0.3) enter(Stage::kLetGo, t, master);
      break;
    case Stage::kLetGo:
      if (in_stage >= 0.4) enter(Stage::kRetreat, t, master);
      break;
    case Stage::kRetreat:
      if (moved) stage_ = Stage::kDone;
      break;
    case Stage::kDone: break;
  }
}

}  // namespace vfix::sim
