#include "vfix/live/live_session.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>

#include <malloc.h>
#include <unistd.h>
#include <ostream>
#include <stdexcept>
#include <thread>
#include <vector>
#include "vfix/teleop/session_summary.hpp"

#include "vfix/constraints/task_config.hpp"
#include "vfix/core/latest_value.hpp"
#include "vfix/core/snapshot_channel.hpp"
#include "vfix/drivers/aravis_stereo.hpp"
#include "vfix/drivers/fake_gige_camera.hpp"
#include "vfix/drivers/force_dimension.hpp"
#include "vfix/drivers/fri/fri_arm.hpp"
#include "vfix/drivers/fri/sim_krc.hpp"
#include "vfix/drivers/netft.hpp"
#include "vfix/drivers/robotiq.hpp"
#include "vfix/drivers/sim_netft.hpp"
#include "vfix/drivers/sim_robotiq.hpp"
#include "vfix/drivers/video_capture_stereo.hpp"
#include "vfix/perception/detector_config.hpp"
#include "vfix/perception/stereo_calibration.hpp"
#include "vfix/pipeline/dataset_stereo_source.hpp"
#include "vfix/pipeline/fixture_pipeline.hpp"
#include "vfix/teleop/bilateral_channel.hpp"
#include "vfix/teleop/log_figures.hpp"
#include "vfix/teleop/log_ring.hpp"
#include "vfix/teleop/mapping.hpp"
#include "vfix/teleop/session.hpp"
#include "vfix/teleop/transparency.hpp"
#if VFIX_HAVE_ROS
#include "vfix/ros/part_set_subscriber.hpp"
#include "vfix/ros/session_publisher.hpp"
#endif

namespace vfix::live {

using Eigen::Vector3d;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop_requested{false};
std::atomic<int> g_stop_signal{0};
void on_stop_signal(int sig) {
  g_stop_signal.store(sig);
  g_stop_requested.store(true);
}

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

template <class F>
bool wait_until(double timeout_s, F&& done) {
  const double until = now_s() + timeout_s;
  while (now_s() < until) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return done();
}

std::string describe(const std::string& name, const DeviceConfig& d) {
  std::string s = "device '" + name + "' (" + d.driver;
  if (!d.host.empty())
    s += " " + d.host + (d.port ? ":" + std::to_string(d.port) : "");
  else if (d.port)
    s += " port " + std::to_string(d.port);
  return s + ")";
}

template <class F>
auto named(const std::string& name, const DeviceConfig& d, F&& open) -> decltype(open()) {
  try {
    return open();
  } catch (const std::exception& e) {
    throw std::runtime_error(describe(name, d) + ": " + e.what());
  }
}

// Every device, in the order they are opened; simulated peers first, so that they outlive the
// drivers that talk to them.
struct Devices {
  std::unique_ptr<drivers::SimNetFt> netft_peer;
  std::unique_ptr<drivers::SimRobotiq> robotiq_peer;
  std::unique_ptr<drivers::FakeGigECamera> gige_peer;
  std::unique_ptr<drivers::FriArm> arm;
  std::unique_ptr<drivers::SimKrc> krc_peer;  // after the arm: it sends to the arm's port
  std::unique_ptr<drivers::NetFtSensor> wrist;
  std::unique_ptr<drivers::RobotiqGripper> gripper;
  std::unique_ptr<devices::StereoSource> cameras;
  std::unique_ptr<drivers::ArmWithWristSensor> arm_with_wrist;
  std::unique_ptr<drivers::ArmWithGripper> slave;
  std::unique_ptr<drivers::ForceDimensionMaster> master;  // last: destroyed first, at zero force
};

void open_arm(const LiveConfig& c, Devices& d) {
  d.arm = named("arm", c.arm, [&] {
    drivers::FriArmConfig a;
    if (c.arm.driver == "sim-krc") {
      a.bind_address = "127.0.0.1";
      a.port = 0;
    } else {
      a.port = static_cast<std::uint16_t>(c.arm.port ? c.arm.port : drivers::fri::kDefaultPort);
    }
    return std::make_unique<drivers::FriArm>(a);
  });
  if (c.arm.driver == "sim-krc") {
    drivers::SimKrcConfig k;
    k.remote_port = d.arm->port();
    k.cycle_s = c.arm.cycle_s;
    // The tool in the middle of the workspace, pointing down.
    k.T_base_tool_start.translation() = 0.5 * (c.workspace_lo_base_m + c.workspace_hi_base_m);
    k.T_base_tool_start.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    d.krc_peer = std::make_unique<drivers::SimKrc>(k);
  }
  if (!wait_until(1.0, [&] { return d.arm->read().valid; }))
    throw std::runtime_error(describe("arm", c.arm) +
                             ": no measurement packet within 1 s (is the KRL program running friOpen?)");
  if (!d.arm->wait_for_mode(drivers::fri::Mode::kCommand, 5.0)) {
    const drivers::FriLink l = d.arm->link();
    throw std::runtime_error(describe("arm", c.arm) + ": not in command mode within 5 s (quality " +
                             std::to_string(static_cast<int>(l.quality)) + ", answer rate " +
                             std::to_string(l.answer_rate) + ")");
  }
  const double measured = d.arm->link().sample_time_s;
  if (std::abs(measured - c.arm.cycle_s) > 1e-4)
    throw std::runtime_error(describe("arm", c.arm) + ": the KRC runs a " + std::to_string(1000 * measured) +
                             " ms cycle, live.yaml says " + std::to_string(1000 * c.arm.cycle_s) + " ms (cycle_ms)");
}

void open_wrist(const LiveConfig& c, Devices& d) {
  drivers::NetFtConfig n;
  n.counts_per_force = c.wrist.counts_per_force;
  n.counts_per_torque = c.wrist.counts_per_torque;
  if (c.wrist.driver == "sim-netft") {
    d.netft_peer = std::make_unique<drivers::SimNetFt>(1000.0, n.counts_per_force, n.counts_per_torque);
    // The untared gripper's weight, 8.8 N down in the base frame, as the wrist sees it.
    // (Probed alone, without the arm: the sensor frame taken as the base frame.)
    const Eigen::Matrix3d R_base_tool =
        d.arm ? Eigen::Matrix3d(d.arm->read().T_base_tool.linear()) : Eigen::Matrix3d::Identity();
    const Eigen::Matrix3d R_base_sensor = R_base_tool * c.R_tool_sensor;
    d.netft_peer->set_wrench(R_base_sensor.transpose() * Vector3d(0, 0, -8.8), Vector3d::Zero());
    n.host = "127.0.0.1";
    n.port = d.netft_peer->port();
  } else {
    n.host = c.wrist.host;
    if (c.wrist.port) n.port = static_cast<std::uint16_t>(c.wrist.port);
  }
  d.wrist = named("wrist", c.wrist, [&] { return std::make_unique<drivers::NetFtSensor>(n); });
  if (!wait_until(1.0, [&] { return d.wrist->read().valid; }))
    throw std::runtime_error(describe("wrist", c.wrist) + ": no healthy record within 1 s");
}

void open_gripper(const LiveConfig& c, Devices& d) {
  drivers::RobotiqConfig g;
  if (c.gripper.driver == "sim-robotiq") {
    d.robotiq_peer = std::make_unique<drivers::SimRobotiq>();
    g.host = "127.0.0.1";
    g.port = d.robotiq_peer->port();
  } else {
    g.transport = c.gripper.transport;
    g.host = c.gripper.host;
    g.port = c.gripper.port ? c.gripper.port : 502;
    g.device = c.gripper.device;
    g.baud = c.gripper.baud;
    g.slave_id = c.gripper.slave_id;
  }
  d.gripper = named("gripper", c.gripper, [&] { return std::make_unique<drivers::RobotiqGripper>(g); });
}

void open_cameras(const LiveConfig& c, const perception::StereoCalibration& calib, Devices& d) {
  const cv::Size size = calib.left.image_size;
  d.cameras = named("cameras", c.cameras, [&]() -> std::unique_ptr<devices::StereoSource> {
    if (c.cameras.driver == "dataset") return pipeline::open_dataset_stereo(c.cameras.path, true);
    if (c.cameras.driver == "video") return drivers::open_video_capture_stereo(c.cameras.left_id, c.cameras.right_id);
    drivers::AravisStereoConfig a;
    a.pixel_format = c.cameras.pixel_format;
    a.exposure_us = c.cameras.exposure_us;
    a.frame_rate_hz = c.cameras.frame_rate_hz;
    a.width = c.cameras.width ? c.cameras.width : size.width;
    a.height = c.cameras.height ? c.cameras.height : size.height;
    if (c.cameras.driver == "sim-gige") {
      // The left camera in-process, or a peer of its own (vfix peer gige) when left_id names it.
      if (c.cameras.left_id.empty()) d.gige_peer = std::make_unique<drivers::FakeGigECamera>("VFIX_LIVE");
      a.left_id = d.gige_peer ? d.gige_peer->id() : c.cameras.left_id;
      a.right_id = "Fake_1";
      a.enable_fake_interface = true;
      a.trigger = drivers::CameraTrigger::kNone;
      a.pair_tolerance_s = 0.6 / a.frame_rate_hz;  // two free-running fakes: more than half a period
    } else {
      a.left_id = c.cameras.left_id;
      a.right_id = c.cameras.right_id;
      a.trigger = c.cameras.trigger;
    }
    return drivers::open_aravis_stereo(a);
  });
  devices::StereoFrame f;
  if (!d.cameras->next(f, 2.0))
    throw std::runtime_error(describe("cameras", c.cameras) + ": no stereo pair within 2 s");
  if (f.left.size() != size)
    throw std::runtime_error(describe("cameras", c.cameras) + ": delivers " + std::to_string(f.left.cols) + "x" +
                             std::to_string(f.left.rows) + " images, the calibration (" + c.calibration_dir +
                             ") is for " + std::to_string(size.width) + "x" + std::to_string(size.height));
}

void open_master(const LiveConfig& c, Devices& d) {
  drivers::ForceDimensionConfig m;
  m.library = c.master.library;
  m.device_id = c.master.device_id;
  m.max_force_N = c.max_master_force_N;
  d.master = named("master", c.master, [&] { return std::make_unique<drivers::ForceDimensionMaster>(m); });
  if (!wait_until(1.0, [&] { return d.master->read().valid; }))
    throw std::runtime_error(describe("master", c.master) + ": no valid state within 1 s");
}

void open_all(const LiveConfig& c, const perception::StereoCalibration& calib, Devices& d) {
  open_arm(c, d);
  open_wrist(c, d);
  open_gripper(c, d);
  if (c.perception.source == "cameras") open_cameras(c, calib, d);
  d.arm_with_wrist = std::make_unique<drivers::ArmWithWristSensor>(*d.arm, *d.wrist, c.R_tool_sensor);
  d.slave = std::make_unique<drivers::ArmWithGripper>(*d.arm_with_wrist, *d.gripper);
  open_master(c, d);
  const Vector3d p = d.slave->read().T_base_tool.translation();
  if (!((p.array() >= c.workspace_lo_base_m.array()).all() && (p.array() <= c.workspace_hi_base_m.array()).all())) {
    std::ostringstream os;
    os << "the tool starts at (" << p.transpose() << ") m, outside limits.workspace_lo/hi_base_m of " << c.file;
    throw std::runtime_error(os.str());
  }
}

std::string vec(const Vector3d& v) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(4) << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return os.str();
}

struct ToolPose {
  double T[16];
};

// What the ROS publisher samples of the loop: the log's record, the tool pose and the guidance
// force in the base frame, through a mailbox of its own (the log ring keeps every row).
struct LoopSample {
  teleop::LogRecord record;
  double T_base_tool[16];
  double F_vf_base_N[3];
};

}  // namespace

int probe_devices(const LiveConfig& c, std::ostream& out) {
  int failed = 0;
  const auto probe = [&](const std::string& name, const DeviceConfig& dc, const std::function<std::string()>& f) {
    try {
      out << name << ": " << dc.driver << ": " << f() << "\n";
    } catch (const std::exception& e) {
      out << name << ": FAILED: " << e.what() << "\n";
      ++failed;
    }
  };
  perception::StereoCalibration calib;
  if (c.perception.source == "cameras") {
    try {
      calib = perception::load_stereo_calibration(c.calibration_dir);
    } catch (const std::exception& e) {
      out << "calibration: FAILED: " << e.what() << "\n";
      ++failed;
    }
  }
  probe("arm", c.arm, [&] {
    Devices d;
    open_arm(c, d);
    const drivers::FriLink l = d.arm->link();
    std::ostringstream os;
    os << "command mode, quality " << static_cast<int>(l.quality) << " (3 = perfect), cycle " << 1000 * l.sample_time_s
       << " ms, answer rate " << l.answer_rate << ", latency " << 1000 * l.latency_s << " ms, tool at "
       << vec(d.arm->read().T_base_tool.translation()) << " m";
    return os.str();
  });
  probe("master", c.master, [&] {
    Devices d;
    open_master(c, d);
    const devices::HapticState s = d.master->read();
    std::ostringstream os;
    os << "handle at " << vec(s.p_master_handle_m) << " m, gripper closure " << s.gripper_closure << ", SDK refresh "
       << d.master->stats().com_freq_khz << " kHz";
    return os.str();
  });
  probe("wrist", c.wrist, [&] {
    Devices d;
    open_wrist(c, d);
    const drivers::Wrench w = d.wrist->read();
    return "force " + vec(w.force_N) + " N, torque " + vec(w.torque_Nm) + " Nm, " +
           std::to_string(d.wrist->figures().records) + " records";
  });
  probe("gripper", c.gripper, [&] {
    Devices d;
    open_gripper(c, d);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const drivers::GripperState g = d.gripper->read();
    return std::string("activated, closure ") + std::to_string(g.closure) +
           (g.object_detected ? ", holding an object" : ", empty");
  });
  if (c.perception.source == "cameras") {
    probe("cameras", c.cameras, [&] {
      Devices d;
      open_cameras(c, calib, d);
      return d.cameras->describe() + ", " + std::to_string(calib.left.image_size.width) + "x" +
             std::to_string(calib.left.image_size.height) + " pairs";
    });
  } else {
    out << "cameras: none of the session's own: parts from " << c.perception.topic << " (ROS)\n";
  }
  return failed;
}

namespace {

// Each device's own figures at the end of the session, for summary.json's "devices".
nlohmann::ordered_json device_figures(const LiveConfig& c, const Devices& d) {
  nlohmann::ordered_json j;
  const drivers::FriLink l = d.arm->link();
  j["arm"] = {{"driver", c.arm.driver},
              {"mode", static_cast<int>(l.mode)},
              {"quality", static_cast<int>(l.quality)},
              {"answer_rate", l.answer_rate},
              {"latency_s", l.latency_s},
              {"jitter_s", l.jitter_s},
              {"miss_rate", l.miss_rate},
              {"received", l.received},
              {"answered", l.answered},
              {"sequence_gaps", l.sequence_gaps},
              {"stale_commands", l.stale_commands}};
  const drivers::ForceDimensionStats m = d.master->stats();
  j["master"] = {{"driver", c.master.driver},
                 {"cycles", m.cycles},
                 {"errors", m.errors},
                 {"stale_forces", m.stale_forces},
                 {"com_freq_khz", m.com_freq_khz}};
  const drivers::NetFtFigures w = d.wrist->figures();
  j["wrist"] = {{"driver", c.wrist.driver}, {"records", w.records}, {"lost", w.lost}, {"bad_status", w.bad_status}};
  const drivers::RobotiqFigures g = d.gripper->figures();
  j["gripper"] = {{"driver", c.gripper.driver},
                  {"polls", g.polls},
                  {"errors", g.errors},
                  {"commands", g.commands},
                  {"reconnects", g.reconnects}};
  if (d.cameras) {
    const devices::StereoSourceFigures cam = d.cameras->figures();
    j["cameras"] = {{"driver", c.cameras.driver},
                    {"pairs", cam.pairs},
                    {"unpaired", cam.unpaired},
                    {"failed", cam.failed},
                    {"max_skew_s", cam.max_skew_s}};
  }
  return j;
}

// The loop's configuration of a live session: real time, the file's limits and the task's capture.
teleop::SessionConfig live_session_config(const LiveConfig& c, const constraints::TaskConfig& task) {
  teleop::SessionConfig session_config;
  session_config.loop.lockstep = false;
  session_config.loop.realtime_priority = true;
  session_config.slave_timeout_s = c.slave_timeout_s;
  session_config.fixture_timeout_s = c.perception.timeout_s;
  session_config.capture_radius_m = task.capture_radius_m;
  session_config.blend_time_s = task.blend_time_s;
  session_config.goal_attracts_held_end = task.goal_attracts_held_end;
  session_config.master_tank.max_force_N = c.max_master_force_N;
  session_config.master_tank.transfer = teleop::EnergyTransfer::kRequest;  // as the slave side's
  return session_config;
}

// Spells of silence of one device, counted in the loop (no allocation): how many, the longest.
struct SilentSpells {
  int cycles = 0;  // of the current spell
  std::int64_t spells = 0;
  double longest_s = 0, began_s = 0;
  void update(bool silent, double t_s) noexcept {
    if (silent) {
      if (cycles++ == 0) {
        ++spells;
        began_s = t_s;
      }
      longest_s = std::max(longest_s, t_s - began_s);
    } else {
      cycles = 0;
    }
  }
};

// The process's resident memory [bytes], from /proc/self/statm (0 when it cannot be read).
double resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  double pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0;
  return pages_resident * static_cast<double>(sysconf(_SC_PAGESIZE));
}

// Off the loop, once a second: resident memory, and a progress line now and then.
class SessionWatch {
 public:
  SessionWatch(double duration_s, std::function<void(const std::string&)> report, std::function<std::string()> status)
      : report_(std::move(report)), status_(std::move(status)) {
    const double every = duration_s > 0 && duration_s <= 120 ? 10.0 : 60.0;
    thread_ = std::thread([this, every] {
      const double start = now_s();
      double next_report = every;
      for (int k = 1; running_.load(); ++k) {
        while (running_.load() && now_s() < start + k) std::this_thread::sleep_for(std::chrono::milliseconds(20));
        if (!running_.load()) break;
        samples_.push_back({static_cast<double>(k), resident_bytes() / 1e6});
        if (k >= next_report) {
          next_report += every;
          if (report_)
            report_(std::to_string(k) + " s: resident memory " + fixed(samples_.back().rss_MB, 1) + " MB, " +
                    status_());
        }
      }
    });
  }
  ~SessionWatch() { stop(); }
  void stop() {
    running_ = false;
    if (thread_.joinable()) thread_.join();
  }
  /// After stop(): resident memory at 10 s (the first sample before that), at the end, its
  /// maximum, and its growth from 10 s on (least squares) [MB/min].
  nlohmann::ordered_json figures() const {
    nlohmann::ordered_json j;
    j["samples"] = samples_.size();
    if (samples_.empty()) return j;
    const Sample& settled = samples_[std::min<std::size_t>(samples_.size() - 1, 9)];
    double max_MB = 0, n = 0, st = 0, sm = 0, stt = 0, stm = 0;
    for (const Sample& x : samples_) {
      max_MB = std::max(max_MB, x.rss_MB);
      if (x.t_s < settled.t_s) continue;
      n += 1;
      st += x.t_s;
      sm += x.rss_MB;
      stt += x.t_s * x.t_s;
      stm += x.t_s * x.rss_MB;
    }
    const double denominator = n * stt - st * st;
    j["rss_MB_at_10s"] = settled.rss_MB;
    j["rss_MB_end"] = samples_.back().rss_MB;
    j["rss_MB_max"] = max_MB;
    j["rss_growth_MB_per_min"] = n >= 2 && denominator > 0 ? 60.0 * (n * stm - st * sm) / denominator : 0.0;
    // The shape of any growth (a leak keeps growing, a fragmenting heap levels off): one sample a minute.
    nlohmann::ordered_json per_minute = nlohmann::ordered_json::array();
    for (std::size_t k = 59; k < samples_.size(); k += 60) per_minute.push_back(samples_[k].rss_MB);
    j["rss_MB_each_minute"] = per_minute;
    return j;
  }

 private:
  static std::string fixed(double v, int digits) {
    std::ostringstream os;
    os << std::fixed << std::setprecision(digits) << v;
    return os.str();
  }
  struct Sample {
    double t_s, rss_MB;
  };
  std::function<void(const std::string&)> report_;
  std::function<std::string()> status_;
  std::vector<Sample> samples_;  // the watch thread's until stop()
  std::atomic<bool> running_{true};
  std::thread thread_;
};

// Perception's side of the session: pairs from the cameras into FixtureSets, on its own thread.
// A gap in the pairs (a camera dropping frames, one camera only) is not a failure: the loop
// fades the guidance out, and the pairs that come again bring it back. Anything else ends it.
struct PerceptionThread {
  std::atomic<bool> running{true}, failed{false};
  std::atomic<long> frames{0};
  std::string error;         // after join()
  long gaps = 0;             // after join(): spells without a pair for camera_timeout_s
  double longest_gap_s = 0;  // after join()
  std::thread thread;
  void join() {
    running = false;
    if (thread.joinable()) thread.join();
  }
};

// The session itself, once the output folder exists; fills `j` (summary.json) as it goes and
// writes it at the end. An exception thrown from here leaves j["stop"] unset unless the summary
// was written: run_live_session then writes one naming the fault.
int run_session(const LiveConfig& c, const LiveOptions& o, nlohmann::ordered_json& j) {
  const fs::path out(o.out_dir);
  const double duration = o.duration_s >= 0 ? o.duration_s : c.duration_s;
  const auto report = [&](const std::string& m) {
    if (o.progress) o.progress(m);
  };
  const constraints::TaskConfig task = constraints::load_task_config(c.task_path);
  const perception::DetectorConfig detector = perception::load_detector_config(c.task_path);
  const bool own_cameras = c.perception.source == "cameras";
  const perception::StereoCalibration calib =
      own_cameras ? perception::load_stereo_calibration(c.calibration_dir) : perception::StereoCalibration{};

  Devices d;
  report("opening the devices");
  open_all(c, calib, d);
  report(own_cameras ? "all devices answer: arm in command mode, master, wrist, gripper and cameras"
                     : "all devices answer: arm in command mode, master, wrist and gripper; parts from " +
                           c.perception.topic + " (ROS)");

  const Eigen::Isometry3d T_base_tool_start = d.slave->read().T_base_tool;
  teleop::MappingConfig mapping_config;
  mapping_config.position_scale = c.position_scale;
  mapping_config.workspace_lo_base_m = c.workspace_lo_base_m;
  mapping_config.workspace_hi_base_m = c.workspace_hi_base_m;
  teleop::MasterSlaveMapping mapping(mapping_config, d.master->read().p_master_handle_m,
                                     T_base_tool_start.translation(), (T_base_tool_start * c.T_tool_camera).linear());
  teleop::SlaveSideConfig slave_config;  // the paper's impedance, as FriArm commands it
  slave_config.tank.transfer = teleop::EnergyTransfer::kRequest;
  teleop::SlaveSide slave_side(*d.slave, slave_config);
  teleop::InProcessChannel channel(slave_side, 0, 0.0, 1);

  // Perception on its own thread: pairs from the cameras, the tool pose from the loop.
  core::SnapshotChannel<constraints::FixtureSet> fixtures;
  core::LatestValue<ToolPose> tool_pose;
  {
    ToolPose p{};
    Eigen::Map<Eigen::Matrix4d>(p.T) = T_base_tool_start.matrix();
    tool_pose.write(p);
  }
  PerceptionThread perception;
#if VFIX_HAVE_ROS
  // Over ROS: the subscriber's thread turns each PartSet into the loop's FixtureSet, and the
  // spells without one are counted as the cameras' gaps would be.
  std::unique_ptr<pipeline::FixturePublisher> ros_publisher;
  std::unique_ptr<ros_bridge::PartSetSubscriber> ros_parts;
  std::atomic<double> last_parts_at{now_s()};
  std::atomic<bool> parts_gap{false};
  if (!own_cameras) {
    ros_publisher = std::make_unique<pipeline::FixturePublisher>(task, fixtures, (out / "fixtures.csv").string());
    ros_parts = std::make_unique<ros_bridge::PartSetSubscriber>(
        c.perception.topic, c.perception.base_frame, c.perception.max_age_s, [&](const constraints::PartSet& parts) {
          const double gap = now_s() - last_parts_at.load();
          last_parts_at = now_s();
          if (parts_gap.load()) report("perception over ROS: PartSets again after " + std::to_string(gap) + " s");
          parts_gap = false;
          perception.longest_gap_s = std::max(perception.longest_gap_s, gap);
          ros_publisher->publish(parts);
          perception.frames.fetch_add(1);
        });
    // A silent topic: the loop fades the guidance out on its own; the watch names the spell.
    perception.thread = std::thread([&] {
      while (perception.running.load()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        const double silent = now_s() - last_parts_at.load();
        if (!parts_gap.load() && silent > c.perception.timeout_s + 0.4 && perception.frames.load() > 0) {
          parts_gap = true;
          ++perception.gaps;
          report("perception over ROS: no PartSet on " + c.perception.topic + " for " + std::to_string(silent) +
                 " s: the guidance fades out");
        }
      }
    });
  }
  // The session's state for RViz and rosbag record, sampled at 50 Hz from the loop's mailbox.
  core::LatestValue<LoopSample> loop_sample;
  std::unique_ptr<ros_bridge::SessionPublisher> ros_state;
  if (!own_cameras) {
    ros_state = std::make_unique<ros_bridge::SessionPublisher>(c.perception.base_frame, "vfix_tool", 50.0,
                                                               [&](ros_bridge::SessionSample* x) {
                                                                 const LoopSample* p = loop_sample.take();
                                                                 if (!p) return false;
                                                                 ros_bridge::fill_session_sample(*p, x);
                                                                 return true;
                                                               });
  }
#endif
  if (own_cameras)
    perception.thread = std::thread([&] {
      try {
        pipeline::FixturePipeline fixture_pipeline(calib, detector, task, fixtures, (out / "fixtures.csv").string());
        devices::StereoFrame f;
        double last_pair = now_s();
        bool in_gap = false;
        while (perception.running.load()) {
          if (!d.cameras->next(f, c.camera_timeout_s)) {
            if (!in_gap) {
              ++perception.gaps;
              report(describe("cameras", c.cameras) + ": no stereo pair for " + std::to_string(c.camera_timeout_s) +
                     " s: the guidance fades out");
            }
            in_gap = true;
            perception.longest_gap_s = std::max(perception.longest_gap_s, now_s() - last_pair);
            continue;
          }
          const double gap = now_s() - last_pair;
          last_pair = now_s();
          if (in_gap) {
            perception.longest_gap_s = std::max(perception.longest_gap_s, gap);
            report(describe("cameras", c.cameras) + ": pairs again after " + std::to_string(gap) + " s");
            in_gap = false;
          }
          const ToolPose* p = tool_pose.latest();  // written once before this thread starts: never null
          Eigen::Isometry3d T_base_tool;
          T_base_tool.matrix() = Eigen::Map<const Eigen::Matrix4d>(p->T);
          fixture_pipeline.process(f.stamp_s, f.left, f.right, T_base_tool * c.T_tool_camera);
          perception.frames.fetch_add(1);
        }
      } catch (const std::exception& e) {
        perception.error = e.what();
        perception.failed = true;
      }
    });

  const teleop::SessionConfig session_config = live_session_config(c, task);
  teleop::Session session(*d.master, channel, fixtures, session_config, &channel);
  teleop::TransparencyLayer transparency(teleop::TransparencyConfig{}, mapping, T_base_tool_start.linear(),
                                         c.position_scale);

  auto logger = std::make_unique<teleop::CsvLogger>((out / "log.csv").string());
  const char* stop_reason = "duration reached";  // set inside the loop: a pointer, no allocation
  int stop_code = 0;
  // A device that stays silent is a fault that ends the session (its force is already zero: the
  // session zeroes the master force within the slave timeout).
  // An arm that answers but left command mode (FRI's link quality fell below OK) holds still under
  // the KRC's controller and comes back once the link is PERFECT again: it is waited for longer.
  constexpr double kSilentToStop_s = 1.0, kNotFollowingToStop_s = 5.0;
  SilentSpells arm_silent, arm_not_following, master_silent;
  report(duration > 0 ? "running for " + std::to_string(duration) + " s (Ctrl-C ends it)" : "running until Ctrl-C");
  SessionWatch watch(duration, report, [&] {
    return "log rows " + std::to_string(logger->written()) + " (" + std::to_string(logger->dropped()) +
           " dropped), perception frames " + std::to_string(perception.frames.load());
  });

  const teleop::SessionStats stats =
      session.run([&](const teleop::LoopState& s, double dt) { return transparency(s, dt); },
                  [&](std::int64_t cycle, double) {
                    if (cycle > 0) {
                      const teleop::LoopState& s = session.last_state();
                      const teleop::LogRecord r = log_record(s, session.last_master_force(), transparency,
                                                             session.master_tank_J(), slave_side.tank().level_J());
                      logger->log(r);
                      ToolPose p{};
                      Eigen::Map<Eigen::Matrix4d>(p.T) = s.slave.T_base_tool.matrix();
                      if (s.slave.valid) tool_pose.write(p);
#if VFIX_HAVE_ROS
                      if (ros_state) {
                        LoopSample x{};
                        x.record = r;
                        std::copy(p.T, p.T + 16, x.T_base_tool);
                        Eigen::Map<Vector3d>(x.F_vf_base_N) = s.F_vf_base_N;
                        loop_sample.write(x);  // wait-free; the publisher takes the newest
                      }
#endif
                      d.gripper->command(s.master.gripper_closure);  // a mailbox write: the gripper's thread sends it
                      const bool arm_answers = s.slave.valid && s.slave_age_s <= session_config.slave_timeout_s + 1e-9;
                      arm_silent.update(!arm_answers, s.t_s);
                      arm_not_following.update(arm_answers && !s.slave.following, s.t_s);
                      master_silent.update(!s.master.valid, s.t_s);
                      if (arm_silent.longest_s > kSilentToStop_s && arm_silent.cycles > 0) {
                        stop_reason = d.wrist->read().valid ? "fault: the arm stopped answering for 1 s"
                                                            : "fault: the wrist sensor stopped answering for 1 s";
                        stop_code = 1;
                        return false;
                      }
                      if (arm_not_following.longest_s > kNotFollowingToStop_s && arm_not_following.cycles > 0) {
                        stop_reason = "fault: the arm stayed out of FRI command mode for 5 s";
                        stop_code = 1;
                        return false;
                      }
                      if (master_silent.longest_s > kSilentToStop_s && master_silent.cycles > 0) {
                        stop_reason = "fault: the master stopped answering for 1 s";
                        stop_code = 1;
                        return false;
                      }
                      if (duration > 0 && s.t_s >= duration) return false;
                    }
                    channel.cycle();
                    if (g_stop_requested.load()) {
                      stop_reason = g_stop_signal.load() == SIGINT ? "stopped by a signal (Ctrl-C)"
                                                                   : "stopped by a signal (SIGTERM or SIGHUP)";
                      return false;
                    }
                    if (perception.failed.load()) {
                      stop_reason = "fault: perception failed";
                      stop_code = 1;
                      return false;
                    }
                    return true;
                  });
  d.master->command_force(Vector3d::Zero());
  watch.stop();
  // The log's failure is reported after the devices are at zero force and the summary is written.
  std::string log_error;
  try {
    logger->close();
  } catch (const std::exception& e) {
    log_error = e.what();
  }
  perception.join();
#if VFIX_HAVE_ROS
  nlohmann::ordered_json ros_figures;
  std::uint64_t ros_figures_published = 0;
  if (ros_parts) {
    const ros_bridge::PartSetSubscriberFigures f = ros_parts->figures();
    const std::string ros_error = ros_parts->last_error();
    ros_parts.reset();  // its thread ends here: nothing writes the perception figures any more
    ros_figures_published = ros_state ? ros_state->published() : 0;
    ros_state.reset();
    const auto ms_at = [&](double q) { return f.ages_s.count() == 0 ? 0.0 : 1000 * f.ages_s.quantile(q); };
    ros_figures = {{"topic", c.perception.topic},
                   {"received", f.received},
                   {"refused", f.refused},
                   {"stale", f.stale},
                   {"age_p50_ms", ms_at(0.5)},
                   {"age_p99_ms", ms_at(0.99)},
                   {"age_max_ms", f.ages_s.count() == 0 ? 0.0 : 1000 * f.ages_s.max()},
                   {"session_states_published", ros_figures_published}};
    if (!ros_error.empty()) ros_figures["last_error"] = ros_error;
  }
#endif

  const teleop::LogFigures figures = logger->figures();
  const double initial = session_config.master_tank.initial_J + slave_config.tank.initial_J;
  j["stop"] = stop_reason;
  if (perception.failed) j["perception_error"] = perception.error;
  j["duration_s"] = figures.duration_s;
  j["t0_monotonic_s"] = session.start_monotonic_s();
  j["perception_frames"] = perception.frames.load();
#if VFIX_HAVE_ROS
  if (!ros_figures.is_null()) j["perception_ros"] = ros_figures;
#endif
  teleop::add_session_figures(j, teleop::SessionRecord{stats, figures, slave_side, channel, initial,
                                                       session_config.master_tank.min_J, logger.get()});
  j["faults"] = {{"arm_silent_spells", arm_silent.spells},
                 {"arm_silent_longest_s", arm_silent.longest_s},
                 {"arm_not_following_spells", arm_not_following.spells},
                 {"arm_not_following_longest_s", arm_not_following.longest_s},
                 {"master_silent_spells", master_silent.spells},
                 {"master_silent_longest_s", master_silent.longest_s},
                 {"camera_gaps", perception.gaps},
                 {"camera_longest_gap_s", perception.longest_gap_s}};
  j["memory"] = watch.figures();
  j["devices"] = device_figures(c, d);
  if (!log_error.empty()) j["log_error"] = log_error;
  teleop::write_summary_json(j, (out / "summary.json").string());
  if (perception.failed) throw std::runtime_error("teleop: " + perception.error);
  if (!log_error.empty()) throw std::runtime_error("teleop: " + log_error);
  report(std::string(stop_reason) + "; outputs in " + o.out_dir + " (log.csv, fixtures.csv, summary.json)");
  return stop_code;
}

}  // namespace

int run_live_session(const LiveConfig& c, const LiveOptions& o) {
  if (o.out_dir.empty()) throw std::runtime_error("teleop: an output folder is required (--out)");
  fs::create_directories(o.out_dir);
  // A fixed mmap threshold: image buffers (megabytes each, allocated and freed every frame) are
  // mapped and unmapped rather than kept in the heap, where glibc's adaptive threshold would let
  // them fragment it and the resident memory of a long session creep up in steps.
  mallopt(M_MMAP_THRESHOLD, 512 * 1024);
  // Ctrl-C, SIGTERM and SIGHUP end the loop; the drivers' own handlers (the master's) zero the
  // force first.
  g_stop_requested = false;
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGHUP, on_stop_signal);
  nlohmann::ordered_json j;
  j["config"] = c.file;
  try {
    return run_session(c, o, j);
  } catch (const std::exception& e) {
    if (!j.contains("stop")) {  // summary.json on every exit path: this one names the fault
      j["stop"] = std::string("fault: ") + e.what();
      j["duration_s"] = 0;
      try {
        teleop::write_summary_json(j, (fs::path(o.out_dir) / "summary.json").string());
      } catch (const std::exception&) {  // the fault itself is the message that matters
      }
    }
    throw;
  }
}

}  // namespace vfix::live
