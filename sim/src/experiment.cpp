#include "vfix/sim/experiment.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include <sstream>
#include <stdexcept>
#include <thread>
#include "vfix/teleop/session_summary.hpp"

#include "ros_trial.hpp"
#include "vfix/constraints/task_config.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/sim/haptic_master.hpp"
#include "vfix/sim/operator.hpp"
#include "vfix/sim/perception_worker.hpp"
#include "vfix/sim/plots.hpp"
#include "vfix/sim/session_view.hpp"
#include "vfix/sim/world.hpp"
#include "vfix/teleop/bilateral_channel.hpp"
#include "vfix/teleop/log_figures.hpp"
#include "vfix/teleop/log_ring.hpp"
#include "vfix/teleop/session.hpp"

namespace vfix::sim {

using Eigen::Vector3d;
namespace fs = std::filesystem;

namespace {

// The gripper's bounding box (tool frame) seen from the camera: the camera-frame box around its
// eight corners, for the detector's self filter; none when the gripper is out of view.
void set_self_filter(const sim::SimWorldConfig& w, const sim::StereoRigSpec& rig, perception::DetectorConfig* d) {
  const Vector3d lo(-0.03, -0.5 * w.gripper_open_gap_m - 0.012, -0.02),
      hi(0.03, 0.5 * w.gripper_open_gap_m + 0.012, 0.16);
  const Eigen::Isometry3d T_camera_tool = w.T_tool_camera.inverse();
  // Out of view: every corner below the image's lower edge (or behind the camera).
  const double tan_half = std::tan(0.5 * rig.fovy_deg * M_PI / 180.0);
  Vector3d mn = Vector3d::Constant(1e9), mx = Vector3d::Constant(-1e9);
  bool in_view = false;
  for (int i = 0; i < 8; ++i) {
    const Vector3d p =
        T_camera_tool * Vector3d((i & 1) ? hi.x() : lo.x(), (i & 2) ? hi.y() : lo.y(), (i & 4) ? hi.z() : lo.z());
    mn = mn.cwiseMin(p);
    mx = mx.cwiseMax(p);
    in_view = in_view || (p.z() > 0 && p.y() < tan_half * p.z());
  }
  if (!in_view) return;
  d->self_filter_min_camera_m = mn;
  d->self_filter_max_camera_m = mx;
}

void check(const ExperimentConfig& c) {
  if (c.out_dir.empty()) throw std::runtime_error("teleop: an output folder is required");
  if (c.task_path.empty()) throw std::runtime_error("teleop: a task file is required");
  if (!(c.delay_s >= 0) || !(c.loss >= 0 && c.loss < 1) || !(c.camera_hz > 0) || !(c.max_duration_s > 0)) {
    throw std::runtime_error("teleop: need delay >= 0, 0 <= loss < 1, camera rate > 0 and a positive duration");
  }
  if (c.ros.enabled && !c.fixtures)
    throw std::runtime_error("teleop: --ros needs the fixtures (without them no camera frame is rendered)");
  if (c.ros.parts_from_topic && !c.ros.enabled) throw std::runtime_error("teleop: parts from a topic need --ros");
  if (c.ros.enabled && !(c.ros.wait_s > 0)) throw std::runtime_error("teleop: the ROS wait must be positive");
  if (c.master_device && c.lockstep)
    throw std::runtime_error("teleop: a real master (" + c.master_name + ") runs in real time, not lock-stepped");
  if (c.master_device && c.ros.enabled)
    throw std::runtime_error("teleop: a real master (" + c.master_name + ") on the simulated world is not on ROS");
}

// Ground truth, for evaluation only: nothing in the loop reads it.
void write_ground_truth(const sim::SimScene& scene, const fs::path& file) {
  std::ofstream truth(file);
  truth << "id,class,x,y,z\n";
  for (const sim::SimBolt& b : scene.bolts) {
    const Vector3d p = b.top_centre_base();
    truth << b.id << ",bolt," << p.x() << "," << p.y() << "," << p.z() << "\n";
  }
  const Vector3d f = scene.fixture.top_centre_base();
  truth << scene.fixture.id << ",fixture," << f.x() << "," << f.y() << "," << f.z() << "\n";
  if (!truth.flush()) throw std::runtime_error(file.string() + ": cannot write");
}

// The operator: a recorded trajectory when the configuration names one, else the human model (which
// sees only the left image) or the oracle (the scripted operator told the true positions).
std::unique_ptr<Operator> make_operator(const ExperimentConfig& c, const sim::SimScene& scene,
                                        const teleop::MasterSlaveMapping& mapping, const SimWorld& world) {
  if (!c.operator_trajectory.empty()) return std::make_unique<TrajectoryOperator>(c.operator_trajectory);
  if (c.operator_model == "human") {
    HumanOperatorConfig hc = c.human;
    hc.seed = c.seed;
    hc.eyes.seed = c.seed;
    hc.video_delay_s = c.delay_s;
    hc.hole_depth_m = scene.fixture.hole_depth_m;  // the person is told the fixture's hole depth
    hc.fixture_height_m = scene.fixture.size_z_m;  // ...and its height
    return std::make_unique<HumanOperator>(mapping, c.position_scale, world.T_base_camera().linear(),
                                           world.config().T_tool_camera.inverse().translation(), hc);
  }
  if (c.operator_model != "oracle")
    throw std::runtime_error("teleop: unknown operator '" + c.operator_model + "' (valid: human, oracle)");
  PickAndPlaceConfig pc;
  pc.seed = c.seed;
  pc.settle_s = 0.1 + 2 * c.delay_s;  // the operator knows the round trip and waits it out
  return std::make_unique<PickAndPlaceOperator>(scene, mapping, c.position_scale, pc);
}

// The roles the task gives: free, every bolt attracts and the fixture does nothing; holding, the
// held bolt does nothing, the other bolts repel and the fixture attracts.
bool roles_right(const constraints::FixtureSet* f, const constraints::TaskState& state,
                 const perception::DetectorConfig& detector) {
  if (!f) return false;
  int bolts = 0;
  bool ok = true, fixture_seen = false;
  for (const constraints::Fixture& fx : f->fixtures()) {
    const constraints::Role role = fx.role(state);
    if (fx.class_name == detector.bolt_class) {
      ++bolts;
      if (state.phase == constraints::TaskState::Phase::kFree)
        ok = ok && role == constraints::Role::kAttract;
      else
        ok = ok && (fx.track_id == state.held_track_id ? role == constraints::Role::kNone
                                                       : role == constraints::Role::kRepel);
    } else if (fx.class_name == detector.fixture_class) {
      fixture_seen = true;
      ok = ok && role == (state.phase == constraints::TaskState::Phase::kFree ? constraints::Role::kNone
                                                                              : constraints::Role::kAttract);
    }
  }
  return ok && bolts > 0 && (state.phase == constraints::TaskState::Phase::kFree || fixture_seen);
}

// Success, from the world's ground truth: the target bolt let go, upright, inside the hole.
// `summary` (if given) takes where the target ended.
bool bolt_placed(const sim::SimWorld& world, const sim::SimScene& scene, int target, TrialSummary* summary = nullptr) {
  if (target < 0) return false;
  const Eigen::Isometry3d T_bolt = world.T_base_bolt(target);
  const sim::SimFixture& f = scene.fixture;
  const double off_axis = (T_bolt.translation().head<2>() - f.top_centre_base().head<2>()).norm();
  const double below_rim = f.top_centre_base().z() - T_bolt.translation().z();
  const double upright = T_bolt.linear()(2, 2);
  if (summary) {
    summary->target_off_axis_m = off_axis;
    summary->target_below_rim_m = below_rim;
    summary->target_tilt_deg = std::acos(std::clamp(upright, -1.0, 1.0)) * 180.0 / M_PI;
  }
  return world.grasped_bolt() < 0 && off_axis < f.hole_radius_m && below_rim > 0.005 && upright > 0.95;
}

// The tool's path, its closest approach to each bolt (the target is known only once the operator
// chose it), and when the target was grasped and let go.
void observe_tool(double t, const Vector3d& tool, const Vector3d& last_tool, int held, const sim::SimWorld& world,
                  int target, std::vector<double>* closest_per_bolt, TrialSummary* summary) {
  summary->path_length_m += (tool - last_tool).norm();
  const std::vector<SimBolt>& bolts = world.scene().bolts;
  for (std::size_t i = 0; i < bolts.size(); ++i) {
    const Vector3d top = world.T_base_bolt(bolts[i].id) * Vector3d(0, 0, bolts[i].height_m());
    (*closest_per_bolt)[i] = std::min((*closest_per_bolt)[i], (tool - top).norm());
  }
  if (held >= 0 && held == target && summary->grasp_time_s < 0) summary->grasp_time_s = t;
  if (held < 0 && summary->grasp_time_s >= 0 && summary->place_time_s < 0) summary->place_time_s = t;
}

// The energy, tank and safety figures of the finished session, into the trial's summary.
void add_session_outcome(const teleop::SessionRecord& r, TrialSummary* summary) {
  summary->delivered_to_operator_J = r.log.delivered_J;
  summary->absorbed_from_operator_J = r.log.absorbed_J;
  summary->max_net_to_operator_J = r.log.max_net_J;
  summary->max_F_vf_holding_N = r.log.max_F_vf_holding_N;
  summary->median_F_ext_holding_N = r.log.median_F_ext_holding_N;
  summary->tank_master_min_J = r.log.tank_master_min_J;
  summary->tank_slave_min_J = r.log.tank_slave_min_J;
  summary->vf_ext_ratio =
      summary->median_F_ext_holding_N > 0 ? summary->max_F_vf_holding_N / summary->median_F_ext_holding_N : 0;
  summary->passive = teleop::passive(r);
  summary->channel_sent_J = r.channel.sent_energy_J();
  summary->channel_received_J = r.channel.received_energy_J();
  summary->overruns = static_cast<long>(r.stats.loop.overruns);
  summary->nonfinite_commands = static_cast<long>(r.stats.nonfinite_commands);
  summary->implausible_commands = static_cast<long>(r.stats.implausible_commands);
  summary->tank_master_overdrawn_cycles = static_cast<long>(r.stats.tank_overdrawn_cycles);
  summary->tank_slave_overdrawn_cycles = r.slave.overdrawn_cycles();
  summary->stale_slave_cycles = static_cast<long>(r.stats.slave_stale_cycles);
}

// summary.json: the trial's own keys, then the session's (teleop/session_summary.hpp).
void write_trial_summary(const ExperimentConfig& c, const TrialSummary& summary, const teleop::SessionRecord& record,
                         const fs::path& file) {
  nlohmann::ordered_json j;
  j["seed"] = summary.seed;
  j["fixtures"] = summary.fixtures;
  j["scheme"] = summary.scheme;
  j["delay_s"] = c.delay_s;
  j["loss"] = c.loss;
  j["transfer"] = teleop::to_string(c.transfer);
  j["low_tank_damping_Ns_m"] = c.low_tank_damping_Ns_m;
  j["downhill_gap_J"] = std::isfinite(c.downhill_gap_J) ? nlohmann::ordered_json(c.downhill_gap_J) : "inf";
  j["display_reserve_J"] = c.display_reserve_J;
  j["wrist"] = wrist_compensated(c) ? "compensated" : wrist_tared(c) ? "tared" : "untared";
  j["lockstep"] = c.lockstep;
  j["operator"] = summary.operator_model;
  j["master"] = c.master_name;
  j["target_bolt"] = summary.target_bolt;
  j["success"] = summary.success;
  j["target_end"] = {{"off_axis_m", summary.target_off_axis_m},
                     {"below_rim_m", summary.target_below_rim_m},
                     {"tilt_deg", summary.target_tilt_deg}};
  j["grasp_time_s"] = summary.grasp_time_s;
  j["holding_phase_at_s"] = summary.holding_phase_at_s;
  j["held_track_id"] = summary.held_track_id;
  j["place_time_s"] = summary.place_time_s;
  j["duration_s"] = summary.duration_s;
  j["path_length_m"] = summary.path_length_m;
  j["closest_approach_other_bolts_m"] = summary.closest_other_bolt_m;
  j["grasp_attempts"] = summary.grasp_attempts;
  j["place_attempts"] = summary.place_attempts;
  j["operator_gave_up"] = summary.operator_gave_up;
  if (summary.operator_model == "human")
    j["lowerings_judged"] = {{"by_feel", summary.lowerings_by_feel},
                             {"by_look", summary.lowerings_by_look},
                             {"nothing_in_view", summary.lowerings_nothing_in_view}};
  j["parts_disturbed"] = summary.parts_disturbed;
  j["contacts_other_parts"] = summary.contacts_other_parts;
  j["perception_error_grasp_m"] = summary.perception_error_grasp_m;
  j["perception_error_release_m"] = summary.perception_error_release_m;
  j["vf_to_ext_ratio"] = summary.vf_ext_ratio;
  j["transparency_holding"] = {{"rms_cmd_minus_fb_N", summary.rms_cmd_minus_fb_holding_N},
                               {"rms_cmd_minus_ext_N", summary.rms_cmd_minus_ext_holding_N}};
  j["roles_free_ok"] = summary.roles_free_ok;
  j["roles_holding_ok"] = summary.roles_holding_ok;
  teleop::add_session_figures(j, record);
  j["perception"] = {{"source", summary.perception_source},
                     {"frames", summary.perception_frames},
                     {"detect_ms_median", summary.perception_ms_median},
                     {"render_ms_median", summary.render_ms_median}};
  if (summary.on_ros) {
    const RosFigures& r = summary.ros;
    j["ros"] = {{"frames_published", r.frames_published},     {"frames_resent", r.frames_resent},
                {"part_sets_received", r.part_sets_received}, {"part_sets_refused", r.part_sets_refused},
                {"part_set_age_p50_s", r.part_set_age_p50_s}, {"part_set_age_max_s", r.part_set_age_max_s},
                {"clock_messages", r.clock_messages},         {"states_published", r.states_published}};
  }
  teleop::write_summary_json(j, file.string());
}

}  // namespace

WristTare parse_wrist_tare(const std::string& word) {
  if (word == "auto") return WristTare::kAuto;
  if (word == "tared") return WristTare::kTared;
  if (word == "untared") return WristTare::kUntared;
  if (word == "compensated") return WristTare::kCompensated;
  throw std::invalid_argument("wrist: '" + word + "' is not one of: auto, tared, untared, compensated");
}

bool wrist_tared(const ExperimentConfig& c) noexcept {
  return c.wrist == WristTare::kTared || c.wrist == WristTare::kCompensated ||
         (c.wrist == WristTare::kAuto && c.delay_s > 0);
}

bool wrist_compensated(const ExperimentConfig& c) noexcept { return c.wrist == WristTare::kCompensated; }

TrialSummary run_trial(const ExperimentConfig& c) {
  check(c);
  fs::create_directories(c.out_dir);
  const fs::path out(c.out_dir);
  const constraints::TaskConfig task = constraints::load_task_config(c.task_path);
  perception::DetectorConfig detector = perception::load_detector_config(c.task_path);

  // The world: a seeded table scene, the tool 15 cm above the table and 16 cm behind the middle of
  // the layout, which the camera then sees ahead.
  std::mt19937 rng(c.seed);
  const sim::SimScene scene = sim::random_scene(sim::SceneRandomization{}, rng);
  const sim::StereoRigSpec rig;
  const sim::SimWorldConfig world_config;
  Eigen::Isometry3d T_start = Eigen::Isometry3d::Identity();
  T_start.translation() =
      Vector3d(scene.table_centre_xy.x() - 0.16, scene.table_centre_xy.y(), scene.table_height_m + 0.15);
  sim::SimWorld world(scene, rig, world_config, T_start, (out / "world").string());
  if (wrist_tared(c)) world.tare_wrist();
  write_ground_truth(scene, out / "scene.csv");
  if (!detector.has_self_filter()) set_self_filter(world_config, rig, &detector);

  sim::SimMasterConfig master_config;
  master_config.seed = c.seed;
  sim::SimHapticMaster simulated_master(master_config);
  devices::HapticDevice& master = c.master_device ? *c.master_device : simulated_master;
  if (c.master_device) {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (!master.read().valid && std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (!master.read().valid)
      throw std::runtime_error("teleop: the master (" + c.master_name + ") gave no valid state within 1 s");
  }

  teleop::MappingConfig mapping_config;
  mapping_config.position_scale = c.position_scale;
  const Vector3d centre(scene.table_centre_xy.x(), scene.table_centre_xy.y(), scene.table_height_m);
  mapping_config.workspace_lo_base_m = centre + Vector3d(-0.25, -0.25, 0.01);
  mapping_config.workspace_hi_base_m = centre + Vector3d(0.25, 0.25, 0.35);
  teleop::MasterSlaveMapping mapping(mapping_config, master.read().p_master_handle_m, world.T_base_tool().translation(),
                                     world.T_base_camera().linear());

  teleop::SlaveSideConfig slave_config;
  slave_config.stiffness_N_m = world_config.stiffness_N_m;
  slave_config.credited_damping_Ns_m =  // the simulated controller's damper, exactly
      2 * world_config.damping_ratio *
      std::sqrt(world_config.stiffness_N_m * (world_config.arm_mass_kg + world_config.gripper_mass_kg));
  if (wrist_compensated(c)) {
    slave_config.wrist_load_mass_kg = world_config.gripper_mass_kg;
    slave_config.wrist_filter_hz = world_config.ft_cutoff_hz;
  }
  slave_config.tank.transfer = c.transfer;
  slave_config.tank.downhill_gap_J = c.downhill_gap_J;
  teleop::SlaveSide slave(world.arm(), slave_config);
  teleop::InProcessChannel channel(slave, static_cast<int>(std::lround(c.delay_s / 0.001)), c.loss, c.seed);

  core::SnapshotChannel<constraints::FixtureSet> fixtures;
  // On ROS: declared before the worker, whose thread publishes through it, so it outlives that
  // thread; its deliveries (parts from the topic) are stopped before the worker goes (stop_ros).
  std::unique_ptr<RosTrial> ros;
  PerceptionHooks hooks;
  if (c.ros.enabled) {
    ros = std::make_unique<RosTrial>(c.ros, rig.calibration(), world_config.T_tool_camera, detector, c.lockstep);
    hooks = ros->hooks();
  }
  std::unique_ptr<SessionView> session_view;  // outlives the worker, whose thread draws into it
  if (c.view) {
    session_view =
        std::make_unique<SessionView>(rig, view_output_for_this_machine(), (out / "view.mp4").string(), c.camera_hz);
    hooks.on_view = [v = session_view.get()](double stamp_s, const cv::Mat& left,
                                             const Eigen::Isometry3d& T_base_camera,
                                             const Eigen::Isometry3d& T_base_tool, const constraints::FixtureSet* f) {
      v->add(stamp_s, left, T_base_camera, T_base_tool.translation(), f);
    };
    if (!c.fixtures) hooks.detect = false;  // rendered for the view only
  }
  std::unique_ptr<PerceptionWorker> worker;
  const auto stop_ros = [](RosTrial* r) {
    if (r) r->stop();
  };
  std::unique_ptr<RosTrial, decltype(stop_ros)> ros_deliveries(ros.get(), stop_ros);
  if (!c.fixtures) std::ofstream(out / "fixtures.csv") << "stamp,version,track_id,class,x,y,z,role_free,role_holding\n";
  if (c.fixtures || session_view) {  // without fixtures, rendered for the view only
    worker = std::make_unique<PerceptionWorker>(world, rig, detector, task, fixtures, (out / "fixtures.csv").string(),
                                                (out / "camera_start.png").string(), hooks);
    if (c.ros.parts_from_topic) {
      ros->take_parts_from_topic(task, fixtures, (out / "fixtures.csv").string(),
                                 [w = worker.get()](double stamp_s) { w->mark_processed(stamp_s); });
    }
  }
  auto roles_reader = fixtures.subscribe();

  int target = -1;  // the operator's choice, once it made it
  // With a real master the person at it is the operator: no model.
  const std::unique_ptr<Operator> op = c.master_device ? nullptr : make_operator(c, scene, mapping, world);
  auto* const human = dynamic_cast<HumanOperator*>(op.get());

  teleop::SessionConfig session_config;
  session_config.loop.lockstep = c.lockstep;
  session_config.loop.realtime_priority = !c.lockstep;
  session_config.capture_radius_m = task.capture_radius_m;
  session_config.blend_time_s = task.blend_time_s;
  session_config.goal_attracts_held_end = task.goal_attracts_held_end;
  session_config.master_tank.transfer = c.transfer;
  session_config.master_tank.downhill_gap_J = c.downhill_gap_J;
  session_config.master_tank.display_reserve_J = c.display_reserve_J;
  session_config.low_tank_damping_Ns_m = c.low_tank_damping_Ns_m;
  teleop::Session session(master, channel, fixtures, session_config, &channel);
  teleop::TransparencyLayer transparency(c.transparency, mapping, world.T_base_tool().linear(), c.position_scale);

  TrialSummary summary;
  summary.seed = c.seed;
  summary.fixtures = c.fixtures;
  summary.operator_model = c.master_device ? "person" : c.operator_trajectory.empty() ? c.operator_model : "trajectory";
  summary.scheme = to_string(c.transparency.scheme);
  summary.tank_min_allowed_J = session_config.master_tank.min_J;
  summary.initial_tanks_J = session_config.master_tank.initial_J + slave_config.tank.initial_J;

  std::vector<teleop::LogRecord> records;
  records.reserve(static_cast<std::size_t>(c.max_duration_s * 1000) + 10);
  std::vector<Vector3d> tool_path;
  tool_path.reserve(records.capacity());
  auto logger = std::make_unique<teleop::CsvLogger>((out / "log.csv").string());

  const double camera_period = 1.0 / c.camera_hz;
  double next_camera_t = 0, pending_frame = -1, done_at = -1, next_progress = 1.0;
  bool checked_free_roles = false, checked_holding_roles = false, perception_failed = false;
  double frame_not_answered = -1;  // lock-stepped, parts from a topic: the frame whose PartSet never came
  Vector3d last_tool = world.T_base_tool().translation();
  std::vector<double> closest_per_bolt(scene.bolts.size(), 1e9);
  std::vector<Eigen::Isometry3d> T_base_bolt_start;
  for (const SimBolt& b : scene.bolts) T_base_bolt_start.push_back(world.T_base_bolt(b.id));
  double last_gripper = 0;
  double cmd_fb_sq = 0, cmd_ext_sq = 0;  // transparency while holding
  long holding_cycles = 0;

  const auto world_step = [&](std::int64_t cycle, double dt) {
    const double t = static_cast<double>(cycle) * dt;
    if (cycle > 0) {  // the previous cycle, as the loop saw and commanded it
      const teleop::LoopState& s = session.last_state();
      const teleop::LogRecord r =
          log_record(s, session.last_master_force(), transparency, session.master_tank_J(), slave.tank().level_J());
      logger->log(r);
      if (records.size() < records.capacity()) records.push_back(r);
      if (ros) {
        RosLoopSample sample;
        sample.record = r;
        Eigen::Map<Eigen::Matrix4d>(sample.T_base_tool) = world.T_base_tool().matrix();
        Eigen::Map<Vector3d>(sample.F_vf_base_N) = s.F_vf_base_N;
        ros->sample(t, sample);
      }
      if (s.phase.phase == constraints::TaskState::Phase::kHolding) {
        const Vector3d F_cmd = session.last_master_force();
        const Vector3d F_ext_now = c.transparency.force_scale * mapping.to_master(world.arm().read().F_ext_base_N);
        cmd_fb_sq += (F_cmd - transparency.feedback_master_N()).squaredNorm();
        cmd_ext_sq += (F_cmd - F_ext_now).squaredNorm();
        ++holding_cycles;
      }
      if (s.phase.phase == constraints::TaskState::Phase::kHolding && summary.holding_phase_at_s < 0) {
        summary.holding_phase_at_s = s.t_s;
        summary.held_track_id = s.phase.held_track_id;
      }
      if (!checked_free_roles && s.t_s >= 0.45 && s.phase.phase == constraints::TaskState::Phase::kFree) {
        summary.roles_free_ok = roles_right(roles_reader->latest(), s.phase, detector);
        checked_free_roles = true;
      }
      if (!checked_holding_roles && s.phase.phase == constraints::TaskState::Phase::kHolding) {
        summary.roles_holding_ok = roles_right(roles_reader->latest(), s.phase, detector);
        checked_holding_roles = true;
      }
    }

    OperatorView view;
    view.t_s = t;
    view.p_tool_base = world.T_base_tool().translation();
    view.grasped_bolt = world.grasped_bolt();
    if (view.grasped_bolt >= 0) view.p_held_bolt_end_base = world.T_base_bolt(view.grasped_bolt).translation();
    if (session_view && cycle > 0) session_view->set_phase(session.last_state().phase);
    if (op) {
      op->act(view, simulated_master);
      target = op->target_bolt_id();
      simulated_master.step(dt);
    } else if (target < 0 && world.grasped_bolt() >= 0) {
      target = world.grasped_bolt();  // the person's choice: the first bolt grasped
    }
    const double gripper = master.read().gripper_closure;
    if (gripper >= 0.5 && last_gripper < 0.5) {
      ++summary.grasp_attempts;
      if (summary.perception_error_grasp_m < 0 && target >= 0) {
        const SimBolt& b =
            *std::find_if(scene.bolts.begin(), scene.bolts.end(), [&](const SimBolt& x) { return x.id == target; });
        const Vector3d top = world.T_base_bolt(target) * Vector3d(0, 0, b.height_m());
        const auto believed = human ? human->believed_base(target) : std::optional<Vector3d>(top);
        if (believed) summary.perception_error_grasp_m = (*believed - top).norm();
      }
    }
    if (gripper < 0.5 && last_gripper >= 0.5 && world.grasped_bolt() == target && target >= 0) {
      const Vector3d hole = scene.fixture.top_centre_base();
      const auto believed = human ? human->believed_base(scene.fixture.id) : std::optional<Vector3d>(hole);
      if (believed) summary.perception_error_release_m = (*believed - hole).norm();
    }
    last_gripper = gripper;
    world.set_gripper(master.read().gripper_closure);  // the gripper command bypasses the channel
    channel.cycle();
    world.step();

    const Vector3d tool = world.T_base_tool().translation();
    observe_tool(t, tool, last_tool, world.grasped_bolt(), world, target, &closest_per_bolt, &summary);
    last_tool = tool;
    if (tool_path.size() < tool_path.capacity()) tool_path.push_back(tool);

    if (t + 1e-9 >= next_camera_t) {
      // The operator's monitor shows the left image after the video's delay (the channel's).
      if (op) op->show(what_the_left_image_shows(world, rig, t, c.delay_s));
      if (worker) {
        worker->offer(t, world);
        pending_frame = t;
      }
      next_camera_t += camera_period;
    }
    if (worker) {
      if (c.lockstep && c.fixtures && pending_frame >= 0 && t + 1e-9 >= pending_frame + c.perception_latency_s) {
        // Parts from a topic: a PartSet 10 s late has its pair sent again (a pair the node could
        // not take, e.g. without its pose), until --ros-wait.
        constexpr double kResendAfterS = 10.0;
        const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(c.ros.wait_s);
        const auto left_s = [&] {
          return std::chrono::duration<double>(give_up - std::chrono::steady_clock::now()).count();
        };
        bool answered =
            worker->wait_processed(pending_frame, c.ros.parts_from_topic ? std::min(kResendAfterS, c.ros.wait_s) : 1e9);
        while (!answered && left_s() > 0 && ros && ros->resend(pending_frame))
          answered = worker->wait_processed(pending_frame, std::min(kResendAfterS, left_s()));
        if (!answered) {
          frame_not_answered = pending_frame;
          return false;
        }
        pending_frame = -1;
      }
      if (worker->failed()) {
        perception_failed = true;
        return false;
      }
    }
    // Progress is I/O: only lock-stepped, where the body is not held to a deadline.
    if (c.progress && c.lockstep && t >= next_progress) {
      next_progress += 1.0;
      std::ostringstream m;
      m.precision(3);
      m << "t = " << t << " s: " << (op ? op->activity() : std::string("the person at the master"));
      c.progress(m.str());
    }
    if (done_at < 0 && (op ? op->done() : bolt_placed(world, scene, target))) done_at = t;
    if (c.stop_requested && c.stop_requested->load(std::memory_order_relaxed)) return false;
    if (done_at >= 0 && t >= done_at + 0.5) return false;
    return t < c.max_duration_s;
  };

  const teleop::SessionStats stats =
      session.run([&](const teleop::LoopState& s, double dt) { return transparency(s, dt); }, world_step);
  logger->close();  // drains log.csv; a failed write is an error
  if (worker) {
    worker->stop();
    if (perception_failed) throw std::runtime_error("teleop: the perception thread failed: " + worker->error());
    const PerceptionStats ps = worker->stats();
    summary.perception_frames = ps.frames;
    summary.perception_ms_median = ps.detect_ms_median;
    summary.render_ms_median = ps.render_ms_median;
  }
  if (ros) {
    ros->stop();
    summary.on_ros = true;
    summary.ros = ros->figures();
    if (c.ros.parts_from_topic) {
      summary.perception_source = "ros";
      summary.perception_frames = static_cast<long>(summary.ros.part_sets_received);
    }
    if (frame_not_answered >= 0) {
      const std::string why = ros->last_error();
      throw std::runtime_error("teleop --ros: no PartSet on " + c.ros.parts_topic + " for the frame at t = " +
                               std::to_string(frame_not_answered) + " s within " + std::to_string(c.ros.wait_s) +
                               " s (did vfix perception-node stop?)" + (why.empty() ? "" : "; last refusal: " + why));
    }
  }

  // Outcome (ground truth) and the log's figures.
  summary.duration_s = records.empty() ? 0 : records.back().t_s;
  summary.target_bolt = target;
  summary.success = bolt_placed(world, scene, target, &summary);
  for (std::size_t i = 0; i < scene.bolts.size(); ++i) {
    if (scene.bolts[i].id == target) continue;
    summary.closest_other_bolt_m = std::min(summary.closest_other_bolt_m, closest_per_bolt[i]);
    const Eigen::Isometry3d T_now = world.T_base_bolt(scene.bolts[i].id), &T0 = T_base_bolt_start[i];
    const double moved = (T_now.translation() - T0.translation()).norm();
    const double turned = Eigen::AngleAxisd(T0.linear().transpose() * T_now.linear()).angle();
    if (moved > 0.005 || turned > 10.0 * M_PI / 180.0) ++summary.parts_disturbed;
  }
  {
    const std::size_t fixture_index = scene.bolts.size();
    for (std::size_t k = 0; k < world.gripper_contact_events().size(); ++k) {
      if (k < scene.bolts.size() && scene.bolts[k].id == target) continue;
      summary.contacts_other_parts += world.gripper_contact_events()[k];
      if (k != fixture_index) summary.contacts_other_parts += world.held_bolt_contact_events()[k];
    }
  }
  if (human) {
    summary.place_attempts = human->place_attempts();
    summary.operator_gave_up = human->gave_up();
    summary.lowerings_by_feel = human->lowerings_judged().by_feel;
    summary.lowerings_by_look = human->lowerings_judged().by_look;
    summary.lowerings_nothing_in_view = human->lowerings_judged().nothing_in_view;
  } else {
    summary.place_attempts = summary.place_time_s >= 0 ? 1 : 0;
  }
  const teleop::LogFigures figures = teleop::log_figures(records);
  const teleop::SessionRecord record{
      stats, figures, slave, channel, summary.initial_tanks_J, summary.tank_min_allowed_J, logger.get()};
  add_session_outcome(record, &summary);
  if (holding_cycles > 0) {
    summary.rms_cmd_minus_fb_holding_N = std::sqrt(cmd_fb_sq / static_cast<double>(holding_cycles));
    summary.rms_cmd_minus_ext_holding_N = std::sqrt(cmd_ext_sq / static_cast<double>(holding_cycles));
  }
  write_trial_summary(c, summary, record, out / "summary.json");

  if (c.write_plots) {
    PlotInput in;
    in.records = &records;
    in.tool_path_base = &tool_path;
    in.scene = &scene;
    in.target_bolt = target;
    in.tank_min_J = summary.tank_min_allowed_J;
    write_plots(in, (out / "plots").string());
  }
  return summary;
}

}  // namespace vfix::sim
