#pragma once
// The simulated world of the teleoperation experiment (MuJoCo): the table scene with free bolts,
// the slave tool under Cartesian impedance control, a two-finger gripper below a wrist
// force-torque sensor, and the eye-in-hand stereo camera's pose.
//
// The arm is represented by what its Cartesian impedance controller makes of it at the flange:
// a body with six joints (translations and small rotations about the base axes) and the arm's
// apparent mass, driven by F = K (x_d - x) - D v (and the rotational analogue), with the weight
// of the flange and gripper compensated as a KRC does with configured load data. The wrist
// sensor sits between flange and gripper; untared it carries the gripper's weight, and
// tare_wrist() zeroes it as the sensor's set-bias command does (a bias held in the sensor's frame).
//
// Grasping: the fingers are driven by position actuators; when they close on a bolt's head (the
// head between the pads and the gap down to its width), the bolt is attached to the gripper by a
// weld constraint at its current relative pose, and released when the gripper opens. The fingers
// themselves do not collide with bolts (documented simplification: no contact grasp).
//
// Frames: base (REP 103, z up); tool = the tool centre point between the finger pads, axes
// parallel to the flange's (identity orientation = the gripper pointing straight down).

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "vfix/devices/slave_robot.hpp"
#include "vfix/sim/scene.hpp"
#include "vfix/sim/stereo_camera.hpp"

namespace vfix::sim {

struct SimWorldConfig {
  double timestep_s = 0.001;
  double stiffness_N_m = 2500.0;        ///< Cartesian impedance, x y z (the paper's values).
  double rot_stiffness_Nm_rad = 300.0;  ///< ...and about x y z.
  double damping_ratio = 0.7;
  double arm_mass_kg = 3.0;      ///< The arm's apparent mass at the flange.
  double gripper_mass_kg = 0.9;  ///< Below the sensor (Robotiq 2F-85: about 0.9 kg).
  double gripper_open_gap_m = 0.085;
  double ft_cutoff_hz = 100.0;  ///< First-order low-pass of the wrist force (the paper's 100 Hz).
  /// The left camera's optical frame in the tool frame (eye-in-hand, fixed on the flange): ahead
  /// of and above the fingers, looking forward and down at the table ahead of the tool.
  Eigen::Isometry3d T_tool_camera = default_hand_eye();
  static Eigen::Isometry3d default_hand_eye();
};

class SimWorld {
 public:
  /// Writes the world's MJCF into `dir` and loads it; the tool starts at `T_base_tool_start`.
  /// Throws std::runtime_error naming the file when MuJoCo rejects the model.
  SimWorld(const SimScene& scene, const StereoRigSpec& rig, const SimWorldConfig& config,
           const Eigen::Isometry3d& T_base_tool_start, const std::string& dir);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  /// One physics step: impedance wrench, gripper, grasp logic, F/T filter. Allocation-free.
  void step() noexcept;

  /// The arm as the loop sees it (its state and impedance set-point).
  devices::SlaveRobot& arm() noexcept;
  /// Makes the arm stop answering (a fault): its state no longer updates.
  void set_arm_answering(bool answering) noexcept;
  /// Gripper command: 0 open .. 1 closed.
  void set_gripper(double closure) noexcept { gripper_cmd_ = closure < 0 ? 0 : closure > 1 ? 1 : closure; }

  double time_s() const noexcept;
  Eigen::Isometry3d T_base_tool() const noexcept;
  Eigen::Isometry3d T_base_camera() const noexcept { return T_base_tool() * config_.T_tool_camera; }
  /// The wrist's filtered force less its bias, base frame [N] (what arm().read() reports).
  Eigen::Vector3d F_ext_base_N() const noexcept;
  /// Takes the wrist's current reading as zero, as a force-torque sensor's set-bias does: the bias
  /// is held in the sensor's frame, so a tilted gripper reads its weight's change of direction.
  void tare_wrist() noexcept;
  double gripper_gap_m() const noexcept;
  /// The bolt id held by the gripper (ground truth), or -1.
  int grasped_bolt() const noexcept { return grasped_ >= 0 ? scene_.bolts[grasped_].id : -1; }
  /// Ground truth: a bolt's pose (its frame at the centre of the shank's end).
  Eigen::Isometry3d T_base_bolt(int bolt_id) const;
  /// True when no drawn geometry (geom groups 0-2: what the cameras render) lies on the segment
  /// from `from_base` to `to_base` [m], the body of part `part_id` (a bolt id or the fixture's id)
  /// excepted: the camera sees that point of the part.
  bool line_of_sight(const Eigen::Vector3d& from_base, const Eigen::Vector3d& to_base, int part_id) const;
  const SimScene& scene() const noexcept { return scene_; }
  const SimWorldConfig& config() const noexcept { return config_; }
  const std::string& mjcf_path() const noexcept { return mjcf_path_; }
  /// Contact events (contacts that begin) between the gripper (palm, fingers, flange) and each
  /// part, and between the held bolt and each part, counted since the start. Parts are indexed
  /// as: the scene's bolts in order, then the fixture, then the distractors.
  const std::vector<int>& gripper_contact_events() const noexcept { return gripper_events_; }
  const std::vector<int>& held_bolt_contact_events() const noexcept { return held_events_; }

  /// The joint positions, for a SimStereoCamera that loaded mjcf_path() to render this state.
  void copy_joint_positions(std::vector<double>* qpos) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SimScene scene_;
  SimWorldConfig config_;
  std::string mjcf_path_;
  double gripper_cmd_ = 0;
  int grasped_ = -1;
  std::vector<int> gripper_events_, held_events_;
  std::vector<char> gripper_touching_, held_touching_, touching_now_gripper_, touching_now_held_;
  Eigen::Vector3d F_filtered_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d wrist_bias_sensor_N_ = Eigen::Vector3d::Zero();
};

}  // namespace vfix::sim
