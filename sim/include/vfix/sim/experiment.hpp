#pragma once
// The paper's experiment in simulation: one seeded trial of the bolt pick-and-place, teleoperated
// through the whole vfix loop (perception on rendered images, fixtures, phase, transparency and
// passivity layers, the delayed channel), with its logs, summary and plots.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>

#include "vfix/devices/haptic_device.hpp"
#include "vfix/sim/human_operator.hpp"
#include "vfix/teleop/energy_tank.hpp"
#include "vfix/teleop/transparency.hpp"

namespace vfix::sim {

/// The simulated session on ROS (`vfix teleop --sim --ros`, docs/ros.md).
struct RosConfig {
  bool enabled = false;
  /// Take the parts from `parts_topic` (vfix perception-node on the published images, in another
  /// process) instead of the session's own detector.
  bool parts_from_topic = false;
  std::string parts_topic = "/vfix/parts";
  std::string base_frame = "base_link";
  /// Parts from the topic: how long to wait for the node to connect, and, lock-stepped, for each
  /// frame's PartSet [s] (wall time) before the trial fails.
  double wait_s = 30.0;
};

enum class WristTare { kAuto, kTared, kUntared, kCompensated };
/// "auto", "tared", "untared", "compensated"; throws std::invalid_argument listing them otherwise.
WristTare parse_wrist_tare(const std::string& word);

struct ExperimentConfig {
  unsigned seed = 1;     ///< Scene, camera start, operator choice and noise.
  bool lockstep = true;  ///< As fast as the machine allows; false: 1 kHz wall clock.
  double delay_s = 0.0;  ///< Master-slave channel delay, each way.
  double loss = 0.0;     ///< Packet loss probability, each way.
  bool fixtures = true;  ///< false: no guidance (perception is not run).
  teleop::TransparencyConfig transparency;
  teleop::EnergyTransfer transfer = teleop::EnergyTransfer::kRequest;  ///< The tanks' transfer rule.
  double low_tank_damping_Ns_m = 20.0;                                ///< teleop::SessionConfig::low_tank_damping_Ns_m.
  double downhill_gap_J = teleop::TankConfig{}.downhill_gap_J;        ///< Both tanks' (inf: off).
  double display_reserve_J = teleop::TankConfig{}.display_reserve_J;  ///< The master tank's.
  /// The wrist sensor at the start: untared, the operator feels the gripper's 8.8 N as in the
  /// paper; tared (the gripper hanging still, open), contact forces and the held part's weight
  /// only. Auto: untared on an undelayed channel, tared on a delayed one, where that steady load,
  /// ramped into the delayed loop at the start, throws the handle (docs/teleop.md). Compensated:
  /// tared, and the slave side takes the gripper's inertia off the force it sends
  /// (teleop::SlaveSideConfig::wrist_load_mass_kg), so a brisk move does not read as a contact.
  WristTare wrist = WristTare::kAuto;
  double position_scale = 4.5;  ///< Tool motion per master motion (the layout within the Omega 7's reach).
  double max_duration_s = 40.0;
  double camera_hz = 30.0;
  double perception_latency_s = 0.03;  ///< Lockstep: a frame's fixtures are published this long after capture.
  std::string task_path;               ///< Task file (fixtures: and perception: sections); required.
  std::string operator_trajectory;     ///< CSV t,x,y,z,gripper; replaces the operator model when set.
  /// "human": HumanOperator (sees only the left image); "oracle": the scripted operator that is
  /// told the true positions (regression tests).
  std::string operator_model = "human";
  HumanOperatorConfig human;  ///< seed and video delay are set from the trial's.
  /// A real haptic master (the Omega 7 through its SDK) in place of the simulated one and its
  /// operator model: the person at it is the operator. Real time only (lockstep false). Not owned.
  devices::HapticDevice* master_device = nullptr;
  std::string master_name = "sim";  ///< For summary.json: "sim", or the device's ("force-dimension").
  /// The camera view a person needs: the left image with the fixtures and the tool drawn over it,
  /// in a window when a display is present, else in DIR/view.mp4 (sim::SessionView).
  bool view = false;
  /// Set (by a Ctrl-C handler) to end the session early; the outputs are written as at the end.
  const std::atomic<bool>* stop_requested = nullptr;
  RosConfig ros;
  std::string out_dir;  ///< log.csv, fixtures.csv, summary.json, plots/*.png, world/.
  bool write_plots = true;
  /// Called about once per simulated second, lock-stepped only (in real time the loop does no I/O).
  std::function<void(const std::string&)> progress;
};

/// Whether the trial tares the wrist: as `wrist` says, auto resolved by the channel's delay.
bool wrist_tared(const ExperimentConfig& c) noexcept;
/// Whether the slave side takes the gripper's inertia off the wrist force (`wrist` compensated).
bool wrist_compensated(const ExperimentConfig& c) noexcept;

/// The session on ROS, in summary.json's "ros".
struct RosFigures {
  std::uint64_t frames_published = 0;    ///< Stereo pairs (with CameraInfo and tf).
  std::uint64_t frames_resent = 0;       ///< Parts from the topic: pairs sent again after 10 s without their PartSet.
  std::uint64_t part_sets_received = 0;  ///< Parts from the topic: PartSets turned into fixtures.
  std::uint64_t part_sets_refused = 0;   ///< ...and refused (frame, not finite, not buildable, stale).
  std::uint64_t clock_messages = 0, states_published = 0;
  double part_set_age_p50_s = 0, part_set_age_max_s = 0;  ///< Capture to arrival, on the session's clock.
};

/// What summary.json holds (SI units; times from the session's start).
struct TrialSummary {
  unsigned seed = 0;
  bool fixtures = true;
  int target_bolt = -1;
  bool success = false;  ///< The target bolt ended inside the fixture's hole.
  /// Where the target ended against the hole (ground truth, for reading a failure): its base's
  /// distance from the hole's axis, how far its base is below the rim (success needs > 5 mm,
  /// off the axis < the hole's radius, upright within 18 degrees, not held); -1 without a target.
  double target_off_axis_m = -1, target_below_rim_m = -1, target_tilt_deg = -1;
  double grasp_time_s = -1;        ///< The gripper took the target bolt (world).
  double holding_phase_at_s = -1;  ///< vfix switched to holding:<id> (-1: never).
  int held_track_id = -1;
  double place_time_s = -1;  ///< The gripper let the bolt go over the hole.
  double duration_s = 0;
  double path_length_m = 0;           ///< Of the tool centre point.
  double closest_other_bolt_m = 1e9;  ///< Tool centre to the top of any other bolt.
  std::string operator_model;
  int grasp_attempts = 0, place_attempts = 0;  ///< Closings of the gripper; lowerings into the hole.
  /// The human model's lowerings judged by a felt stop, by the look after them, or taken as in
  /// with no part or table mark in view to judge by (HumanOperator::lowerings_judged()).
  int lowerings_by_feel = 0, lowerings_by_look = 0, lowerings_nothing_in_view = 0;
  bool operator_gave_up = false;
  int parts_disturbed = 0;
  /// Contacts that began between the gripper or the held bolt and any part but the target (the
  /// held bolt touching the fixture is placing, not counted).
  int contacts_other_parts = 0;  ///< Other bolts that ended > 5 mm or 10 degrees from where they stood.
  /// The operator's belief against the truth [m]: the target's head at the first closing, the
  /// hole at the release (-1: not reached; the oracle is told the truth: 0).
  double perception_error_grasp_m = -1, perception_error_release_m = -1;
  double max_F_vf_holding_N = 0, median_F_ext_holding_N = 0, vf_ext_ratio = 0;
  /// Transparency while holding, master frame, RMS over the cycles: of F_cmd - F_fb (what the
  /// passivity layer and the guidance changed of the feedback) and of F_cmd - F_ext (the wrist's
  /// force at that instant, as the feedback would turn it: delay included) [N]; 0 if never held.
  double rms_cmd_minus_fb_holding_N = 0, rms_cmd_minus_ext_holding_N = 0;
  bool roles_free_ok = false;     ///< At start every bolt attracts (the fixture does nothing).
  bool roles_holding_ok = false;  ///< At grasp the other bolts repel and the fixture attracts.
  double tank_master_min_J = 0, tank_slave_min_J = 0, tank_min_allowed_J = 0;
  double initial_tanks_J = 0;           ///< Master + slave at start.
  double delivered_to_operator_J = 0;   ///< Sum of the positive F_cmd(k-1) . dp_master(k), from the log.
  double absorbed_from_operator_J = 0;  ///< ...and of the negative ones.
  double max_net_to_operator_J =
      0;  ///< Largest running sum of F_cmd(k-1) . dp_master(k): passive if <= initial_tanks_J.
  bool passive = false;
  double channel_sent_J = 0, channel_received_J = 0;
  long overruns = 0;
  long nonfinite_commands = 0, implausible_commands = 0, stale_slave_cycles = 0;
  long tank_master_overdrawn_cycles = 0, tank_slave_overdrawn_cycles = 0;  ///< Acceleration bound broken.
  long perception_frames = 0;
  std::string perception_source = "own";  ///< "own": the session's detector; "ros": a PartSet topic.
  bool on_ros = false;
  RosFigures ros;
  double perception_ms_median = 0, render_ms_median = 0;
  std::string scheme;
};

/// Runs one trial and writes its outputs into config.out_dir. Throws std::runtime_error naming
/// what failed (task file, output folder, the perception thread).
TrialSummary run_trial(const ExperimentConfig& config);

}  // namespace vfix::sim
