#include <arpa/inet.h>

#include <yaml-cpp/yaml.h>
#include "vfix/core/yaml_file.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <stdexcept>

#include "vfix/live/live_session.hpp"

namespace vfix::live {

namespace fs = std::filesystem;

namespace {

struct Reader {
  std::string file;

  [[noreturn]] void fail(const YAML::Node& node, const std::string& field, const std::string& msg) const {
    std::ostringstream os;
    os << file;
    if (node.Mark().line >= 0) os << ":" << node.Mark().line + 1;
    os << ": " << field << ": " << msg;
    throw std::runtime_error(os.str());
  }

  void keys(const YAML::Node& map, const std::string& where, const std::set<std::string>& allowed) const {
    if (!map.IsMap()) fail(map, where, "expected a mapping");
    for (const auto& kv : map) {
      const std::string key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, where.empty() ? key : where + "." + key, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  template <class T>
  T get(const YAML::Node& map, const std::string& key, const std::string& where, const T& fallback,
        bool required = false) const {
    const YAML::Node n = map[key];
    const std::string field = where.empty() ? key : where + "." + key;
    if (!n) {
      if (required) fail(map, field, "missing");
      return fallback;
    }
    try {
      return n.as<T>();
    } catch (const YAML::Exception&) {
      fail(n, field, "not a valid value");
    }
  }

  Eigen::Vector3d vec3(const YAML::Node& map, const std::string& key, const std::string& where,
                       const Eigen::Vector3d& fallback) const {
    const YAML::Node n = map[key];
    if (!n) return fallback;
    const std::string field = where.empty() ? key : where + "." + key;
    if (!n.IsSequence() || n.size() != 3) fail(n, field, "expected [x, y, z]");
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) {
      try {
        v[i] = n[i].as<double>();
      } catch (const YAML::Exception&) {
        fail(n, field, "expected three numbers");
      }
      if (!std::isfinite(v[i])) fail(n, field, "expected finite numbers");
    }
    return v;
  }

  // rpy_deg: roll about x, then pitch about y, then yaw about z (R = Rz Ry Rx); or matrix: 3x3 rows.
  Eigen::Matrix3d rotation(const YAML::Node& map, const std::string& where) const {
    if (map["matrix"]) {
      const YAML::Node m = map["matrix"];
      if (!m.IsSequence() || m.size() != 3) fail(m, where + ".matrix", "expected three rows of three numbers");
      Eigen::Matrix3d R;
      for (int r = 0; r < 3; ++r) {
        if (!m[r].IsSequence() || m[r].size() != 3) fail(m, where + ".matrix", "expected three rows of three numbers");
        for (int c = 0; c < 3; ++c) R(r, c) = m[r][c].as<double>();
      }
      if (!((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() < 1e-6 && R.determinant() > 0))
        fail(m, where + ".matrix", "is not a rotation (orthonormal with determinant +1)");
      return R;
    }
    const Eigen::Vector3d rpy = vec3(map, "rpy_deg", where, Eigen::Vector3d::Zero()) * M_PI / 180.0;
    return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  }

  std::string path(const YAML::Node& map, const std::string& key, const std::string& where, bool required) const {
    const std::string p = get<std::string>(map, key, where, "", required);
    if (p.empty()) return p;
    const fs::path resolved = fs::path(p).is_absolute() ? fs::path(p) : fs::path(file).parent_path() / p;
    return resolved.lexically_normal().string();
  }

  // A word of a fixed set, turned into its enum; an error names the field and the valid words.
  template <class Parse>
  auto word(const YAML::Node& n, const char* key, const std::string& where, const char* fallback, Parse parse) const {
    const std::string w = get<std::string>(n, key, where, fallback);
    try {
      return parse(w);
    } catch (const std::invalid_argument& e) {
      fail(n[key], where + "." + key, e.what());
    }
  }

  DeviceConfig device(const YAML::Node& devices, const std::string& name, const std::set<std::string>& drivers) const {
    const std::string where = "devices." + name;
    const YAML::Node n = devices[name];
    if (!n) fail(devices, where, "missing");
    keys(n, where, {"driver",  "host",     "port",     "library",      "device_id",        "transport",
                    "device",  "baud",     "slave_id", "cycle_ms",     "counts_per_force", "counts_per_torque",
                    "left_id", "right_id", "trigger",  "pixel_format", "frame_rate_hz",    "exposure_us",
                    "width",   "height",   "path"});
    DeviceConfig d;
    d.driver = get<std::string>(n, "driver", where, "", true);
    if (!drivers.count(d.driver)) {
      std::string list;
      for (const std::string& a : drivers) list += (list.empty() ? "" : ", ") + a;
      fail(n["driver"], where + ".driver", "'" + d.driver + "' is not one of: " + list);
    }
    d.host = get<std::string>(n, "host", where, "");
    d.port = get<int>(n, "port", where, 0);
    if (d.port < 0 || d.port > 65535)
      fail(n["port"], where + ".port", "must be 1..65535 (or left out for the device's default)");
    d.library = n["library"] && get<std::string>(n, "library", where, "").find('/') != std::string::npos
                    ? path(n, "library", where, false)
                    : get<std::string>(n, "library", where, "libdhd.so");
    d.device_id = get<int>(n, "device_id", where, -1);
    d.transport = word(n, "transport", where, "tcp", drivers::parse_modbus_transport);
    d.device = get<std::string>(n, "device", where, "");
    d.baud = get<int>(n, "baud", where, 115200);
    d.slave_id = get<int>(n, "slave_id", where, 9);
    d.cycle_s = get<double>(n, "cycle_ms", where, 5.0) / 1000.0;
    d.counts_per_force = get<double>(n, "counts_per_force", where, 1e6);
    d.counts_per_torque = get<double>(n, "counts_per_torque", where, 1e6);
    d.left_id = get<std::string>(n, "left_id", where, "");
    d.right_id = get<std::string>(n, "right_id", where, "");
    d.trigger = word(n, "trigger", where, "hardware", drivers::parse_camera_trigger);
    d.pixel_format = word(n, "pixel_format", where, "Mono8", drivers::parse_pixel_format);
    d.frame_rate_hz = get<double>(n, "frame_rate_hz", where, 30.0);
    d.exposure_us = get<double>(n, "exposure_us", where, 0.0);
    d.width = get<int>(n, "width", where, 0);
    d.height = get<int>(n, "height", where, 0);
    d.path = path(n, "path", where, false);
    if (!(d.cycle_s >= 0.001 - 1e-12 && d.cycle_s <= 0.020 + 1e-12))
      fail(n, where + ".cycle_ms", "must be within 1..20 (friOpen)");
    const bool needs_host = d.driver == "fri" ? false
                                              : d.driver == "netft" || (d.driver == "robotiq" &&
                                                                        d.transport == drivers::ModbusTransport::kTcp);
    if (needs_host && d.host.empty()) fail(n, where + ".host", "missing (the device's IPv4 address)");
    in_addr parsed{};
    if (!d.host.empty() && inet_pton(AF_INET, d.host.c_str(), &parsed) != 1) {
      fail(n["host"], where + ".host", "'" + d.host + "' is not an IPv4 address (e.g. 192.168.1.11)");
    }
    if (d.driver == "aravis" && (d.left_id.empty() || d.right_id.empty()))
      fail(n, where, "aravis needs left_id and right_id");
    if (d.driver == "video" && (d.left_id.empty() || d.right_id.empty()))
      fail(n, where, "video needs left_id and right_id (V4L2 indices or paths)");
    if (d.driver == "dataset" && d.path.empty()) fail(n, where + ".path", "missing (the dataset folder)");
    return d;
  }
};

}  // namespace

LiveConfig load_live_config(const std::string& file) {
  if (!fs::exists(file)) throw std::runtime_error(file + ": no such file (the live session's configuration)");
  const YAML::Node root = core::parse_yaml_strictly(core::read_text_file(file), file, {});
  const Reader r{file};
  r.keys(root, "", {"task", "calibration", "duration_s", "frames", "limits", "devices", "perception"});
  LiveConfig c;
  c.file = file;
  if (const YAML::Node p = root["perception"]) {
    r.keys(p, "perception", {"source", "topic", "base_frame", "timeout_ms", "max_age_ms"});
    c.perception.source = r.get<std::string>(p, "source", "perception", "cameras");
    if (c.perception.source != "cameras" && c.perception.source != "ros")
      r.fail(p["source"], "perception.source", "'" + c.perception.source + "' is not one of: cameras, ros");
#if !VFIX_HAVE_ROS
    if (c.perception.source == "ros")
      r.fail(p["source"], "perception.source",
             "ros: this vfix was built without ROS (scripts/install-deps.sh installs ROS 1; CMake option VFIX_ROS)");
#endif
    c.perception.topic = r.get<std::string>(p, "topic", "perception", c.perception.topic);
    c.perception.base_frame = r.get<std::string>(p, "base_frame", "perception", c.perception.base_frame);
    if (c.perception.source == "cameras" && (p["topic"] || p["base_frame"] || p["max_age_ms"]))
      r.fail(p, "perception", "topic, base_frame and max_age_ms apply to source: ros");
    c.perception.max_age_s = r.get<double>(p, "max_age_ms", "perception", 1000 * c.perception.max_age_s) / 1000.0;
    if (!(c.perception.max_age_s > 0 && c.perception.max_age_s <= 10.0))
      r.fail(p["max_age_ms"], "perception.max_age_ms", "must be in (0, 10000]");
    // Over ROS the parts come at the node's rate (its frame time, ~0.1-0.2 s at 1292x964 here),
    // not the cameras': a shorter wait would fade the guidance between two PartSets.
    c.perception.timeout_s =
        r.get<double>(p, "timeout_ms", "perception", c.perception.source == "ros" ? 300.0 : 100.0) / 1000.0;
    if (!(c.perception.timeout_s > 0 && c.perception.timeout_s <= 2.0))
      r.fail(p["timeout_ms"], "perception.timeout_ms", "must be in (0, 2000]");
  }
  const bool own_cameras = c.perception.source == "cameras";
  c.task_path = r.path(root, "task", "", true);
  c.calibration_dir = r.path(root, "calibration", "", own_cameras);
  if (!own_cameras && root["calibration"])
    r.fail(root["calibration"], "calibration",
           "not used with perception.source ros (the camera side's node has the calibration)");
  c.duration_s = r.get<double>(root, "duration_s", "", 0.0);
  if (!(c.duration_s >= 0)) r.fail(root["duration_s"], "duration_s", "must be >= 0 (0: until Ctrl-C)");

  const YAML::Node frames = root["frames"];
  if (!frames) r.fail(root, "frames", "missing (the hand-eye transform T_tool_camera at least)");
  r.keys(frames, "frames", {"T_tool_camera", "R_tool_sensor"});
  const YAML::Node hand_eye = frames["T_tool_camera"];
  if (!hand_eye) r.fail(frames, "frames.T_tool_camera", "missing (the left optical frame in the tool frame)");
  r.keys(hand_eye, "frames.T_tool_camera", {"translation_m", "rpy_deg", "matrix"});
  if (!hand_eye["translation_m"]) r.fail(hand_eye, "frames.T_tool_camera.translation_m", "missing");
  c.T_tool_camera.translation() = r.vec3(hand_eye, "translation_m", "frames.T_tool_camera", Eigen::Vector3d::Zero());
  c.T_tool_camera.linear() = r.rotation(hand_eye, "frames.T_tool_camera");
  if (c.T_tool_camera.translation().norm() > 0.5)
    r.fail(hand_eye, "frames.T_tool_camera.translation_m",
           "is more than 0.5 m from the tool: an eye-in-hand camera is on the flange");
  if (frames["R_tool_sensor"]) {
    r.keys(frames["R_tool_sensor"], "frames.R_tool_sensor", {"rpy_deg", "matrix"});
    c.R_tool_sensor = r.rotation(frames["R_tool_sensor"], "frames.R_tool_sensor");
  }

  if (const YAML::Node limits = root["limits"]) {
    r.keys(limits, "limits",
           {"position_scale", "workspace_lo_base_m", "workspace_hi_base_m", "max_master_force_N", "slave_timeout_ms",
            "camera_timeout_ms"});
    c.position_scale = r.get<double>(limits, "position_scale", "limits", c.position_scale);
    c.workspace_lo_base_m = r.vec3(limits, "workspace_lo_base_m", "limits", c.workspace_lo_base_m);
    c.workspace_hi_base_m = r.vec3(limits, "workspace_hi_base_m", "limits", c.workspace_hi_base_m);
    c.max_master_force_N = r.get<double>(limits, "max_master_force_N", "limits", c.max_master_force_N);
    c.slave_timeout_s = r.get<double>(limits, "slave_timeout_ms", "limits", 1000 * c.slave_timeout_s) / 1000.0;
    c.camera_timeout_s = r.get<double>(limits, "camera_timeout_ms", "limits", 1000 * c.camera_timeout_s) / 1000.0;
    if (!(c.position_scale > 0 && c.position_scale <= 20))
      r.fail(limits, "limits.position_scale", "must be in (0, 20]");
    if (!(c.workspace_lo_base_m.array() < c.workspace_hi_base_m.array()).all())
      r.fail(limits, "limits.workspace_lo_base_m", "must be below workspace_hi_base_m on every axis");
    if (!(c.max_master_force_N > 0 && c.max_master_force_N <= 12))
      r.fail(limits, "limits.max_master_force_N", "must be in (0, 12] (the Omega 7's continuous force)");
    if (!(c.camera_timeout_s > 0)) r.fail(limits, "limits.camera_timeout_ms", "must be > 0");
  }

  const YAML::Node devices = root["devices"];
  if (!devices) r.fail(root, "devices", "missing");
  r.keys(devices, "devices", {"arm", "master", "wrist", "gripper", "cameras"});
  c.arm = r.device(devices, "arm", {"fri", "sim-krc"});
  c.master = r.device(devices, "master", {"force-dimension"});
  c.wrist = r.device(devices, "wrist", {"netft", "sim-netft"});
  c.gripper = r.device(devices, "gripper", {"robotiq", "sim-robotiq"});
  if (own_cameras) {
    c.cameras = r.device(devices, "cameras", {"aravis", "sim-gige", "video", "dataset"});
  } else if (devices["cameras"]) {
    r.fail(devices["cameras"], "devices.cameras",
           "not used with perception.source ros (the parts come from " + c.perception.topic + ")");
  }
  // The arm's state changes once per FRI cycle: a shorter timeout would call every cycle stale.
  if (c.slave_timeout_s < 2 * c.arm.cycle_s)
    r.fail(root["limits"] ? root["limits"] : root, "limits.slave_timeout_ms",
           "must be at least two FRI cycles (" + std::to_string(2000 * c.arm.cycle_s) + " ms with cycle_ms " +
               std::to_string(1000 * c.arm.cycle_s) + ")");
  if (c.slave_timeout_s > 0.05)
    r.fail(root["limits"], "limits.slave_timeout_ms", "must be at most 50 ms (the master force goes to zero after it)");
  return c;
}

}  // namespace vfix::live
