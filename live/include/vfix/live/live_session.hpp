#pragma once
// The live session: vfix teleop --config live.yaml on devices (docs/hardware.md, "The live session", documents
// live.yaml). Each device is either the real one or a simulated peer that vfix starts in-process
// and talks to through the same driver and protocol (the hardware-in-the-loop dry run):
//   arm      fri (KUKA LWR4+, FRI 1.0 over UDP)          | sim-krc (SimKrc on loopback)
//   master   force-dimension (libdhd via dlopen; a path to the tests' fake libdhd.so also works)
//   wrist    netft (ATI Net F/T, RDT over UDP)            | sim-netft
//   gripper  robotiq (2F-85, Modbus TCP or RTU)           | sim-robotiq (a Modbus TCP server)
//   cameras  aravis (two GigE Vision cameras)             | sim-gige (Aravis's GigE fake on lo + Fake_1)
//            | video (two V4L2 devices) | dataset (a recorded dataset played back)
// Each simulated peer can also run as a process of its own (vfix peer krc|netft|robotiq|gige), the
// session reaching it through the real driver on loopback (fri, netft, robotiq; sim-gige with
// left_id naming the peer's camera), so that faults can be injected from outside: SIGSTOP, or the
// peer's --fault schedule.
// Every device is checked before the loop starts (a message naming the device and what failed),
// inconsistent frames or limits are refused, and every device is brought to zero force on Ctrl-C,
// on any fault and at the end.

#include <Eigen/Geometry>
#include <functional>
#include <iosfwd>
#include <string>

#include "vfix/drivers/aravis_stereo.hpp"
#include "vfix/drivers/robotiq.hpp"

namespace vfix::live {

struct DeviceConfig {
  std::string driver;  ///< As listed above.
  std::string host, library, device, left_id, right_id, path;
  drivers::ModbusTransport transport = drivers::ModbusTransport::kTcp;
  drivers::CameraTrigger trigger = drivers::CameraTrigger::kHardware;
  drivers::PixelFormat pixel_format = drivers::PixelFormat::kMono8;
  int port = 0, baud = 115200, slave_id = 9, device_id = -1;
  double cycle_s = 0.005;  ///< FRI: the KRL program's friOpen cycle.
  double counts_per_force = 1e6, counts_per_torque = 1e6;
  double frame_rate_hz = 30, exposure_us = 0;
  int width = 0, height = 0;
};

/// Where the session's parts come from.
struct PerceptionSourceConfig {
  std::string source = "cameras";  ///< cameras: a perception thread of the session's own; ros: PartSets from a topic.
  std::string topic = "/vfix/parts";     ///< ros: a vfix_msgs/PartSet topic (vfix perception-node's).
  std::string base_frame = "base_link";  ///< ros: the frame the PartSets must be in.
  double timeout_s = 0.1;                ///< No new parts for this long: the guidance starts to fade (0.3 s over ros).
  double max_age_s = 0.5;  ///< ros: a PartSet older than this on arrival (capture to receipt) is not used.
};

struct LiveConfig {
  std::string file;  ///< Where it was read from (errors name it).
  std::string task_path, calibration_dir;
  double duration_s = 0;                                            ///< 0: until Ctrl-C.
  Eigen::Isometry3d T_tool_camera = Eigen::Isometry3d::Identity();  ///< Hand-eye: left optical frame in the tool frame.
  Eigen::Matrix3d R_tool_sensor = Eigen::Matrix3d::Identity();      ///< Wrist sensor frame in the tool frame.
  double position_scale = 4.5;
  Eigen::Vector3d workspace_lo_base_m{0.2, -0.4, 0.0}, workspace_hi_base_m{0.8, 0.4, 0.5};
  double max_master_force_N = 12.0;
  double slave_timeout_s = 0.010;
  double camera_timeout_s = 0.5;  ///< Perception: no pair for this long is an error.
  PerceptionSourceConfig perception;
  DeviceConfig arm, master, wrist, gripper, cameras;  ///< cameras: driver empty with perception over ROS.
};

/// Reads and checks live.yaml. Throws std::runtime_error naming the file and the field: a
/// missing or unknown key, a driver that does not exist, a workspace box that is empty, a scale
/// or force limit out of range (the Omega 7 gives 12 N), a slave timeout shorter than two FRI
/// cycles (the arm's state changes only once per cycle), a hand-eye rotation that is not one,
/// cameras with perception over ROS (or none without), ROS in a vfix built without it.
LiveConfig load_live_config(const std::string& path);

/// vfix devices: opens every device, reads it and prints what it found, one block per device.
/// Returns the number of devices that failed (each named on `out` with the reason).
int probe_devices(const LiveConfig& config, std::ostream& out);

struct LiveOptions {
  std::string out_dir;
  double duration_s = -1;  ///< Overrides the file's when >= 0.
  std::function<void(const std::string&)> progress;
};

/// vfix teleop --config: checks the devices, runs the session in real time until the duration
/// ends or Ctrl-C, writes log.csv, fixtures.csv and summary.json into out_dir. Returns 0 when it
/// ran to the end without a fault; throws std::runtime_error naming the device that failed.
int run_live_session(const LiveConfig& config, const LiveOptions& options);

}  // namespace vfix::live
