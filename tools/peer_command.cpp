// vfix peer krc|netft|robotiq|gige: one simulated device as a process of its own, for a dry run
// in which faults are injected from outside (SIGSTOP, SIGKILL) or on a schedule (--fault).
#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "vfix/drivers/fake_gige_camera.hpp"
#include "vfix/drivers/fri/sim_krc.hpp"
#include "vfix/drivers/peer_fault.hpp"
#include "vfix/drivers/sim_netft.hpp"
#include "vfix/drivers/sim_robotiq.hpp"

namespace vfix::tools {

namespace {

std::atomic<bool> g_peer_stop{false};
std::atomic<bool> g_schedule_started{false};
void on_peer_signal(int) { g_peer_stop.store(true); }
void on_schedule_signal(int) { g_schedule_started.store(true); }

double monotonic_s() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

struct ScheduledFault {
  drivers::PeerFault kind;
  double at_s, duration_s;  // after the schedule's start: 'ready', or SIGUSR1 with --schedule-on-sigusr1
};

// "KIND@START+DURATION", e.g. garbage@5+1.5; throws naming the option and what is valid.
ScheduledFault parse_fault(const std::string& spec) {
  const std::size_t at = spec.find('@'), plus = spec.find('+', at == std::string::npos ? 0 : at);
  const std::string valid = " (expected KIND@START+DURATION in seconds, KIND silent, garbage or closed)";
  if (at == std::string::npos || plus == std::string::npos) throw std::invalid_argument("--fault " + spec + valid);
  ScheduledFault f{};
  try {
    f.kind = drivers::parse_peer_fault(spec.substr(0, at));
    std::size_t used = 0;
    f.at_s = std::stod(spec.substr(at + 1, plus - at - 1), &used);
    if (used != plus - at - 1) throw std::invalid_argument("start");
    f.duration_s = std::stod(spec.substr(plus + 1), &used);
    if (used != spec.size() - plus - 1) throw std::invalid_argument("duration");
  } catch (const std::exception& e) {
    throw std::invalid_argument("--fault " + spec + ": " + e.what() + valid);
  }
  if (f.kind == drivers::PeerFault::kNone || !(f.at_s >= 0) || !(f.duration_s > 0) || f.at_s > 1e6 ||
      f.duration_s > 1e6)
    throw std::invalid_argument("--fault " + spec + ": a fault other than none, a start >= 0 and a duration > 0" +
                                valid);
  return f;
}

struct PeerOptions {
  std::string kind, remote_host = "127.0.0.1", serial = "VFIX_PEER";
  int port = 0, remote_port = 0;
  double cycle_ms = 5, rate_hz = 1000, duration_s = 0;
  double counts_per_force = 1e6, counts_per_torque = 1e6;
  std::vector<double> tool_start_m{0.5, 0.0, 0.235}, force_N{0, 0, 8.8};
  std::vector<std::string> faults;
  bool schedule_on_sigusr1 = false;
};

int run_peer(const PeerOptions& o) {
  std::vector<ScheduledFault> schedule;
  for (const std::string& f : o.faults) schedule.push_back(parse_fault(f));
  std::unique_ptr<drivers::SimKrc> krc;
  std::unique_ptr<drivers::SimNetFt> netft;
  std::unique_ptr<drivers::SimRobotiq> robotiq;
  std::unique_ptr<drivers::FakeGigECamera> gige;
  if (o.kind == "krc") {
    if (o.remote_port <= 0 || o.remote_port > 65535)
      throw std::invalid_argument("peer krc: --remote-port (the FRI remote's port, 1..65535) is required");
    drivers::SimKrcConfig k;
    k.remote_host = o.remote_host;
    k.remote_port = static_cast<std::uint16_t>(o.remote_port);
    k.cycle_s = o.cycle_ms / 1000.0;
    k.T_base_tool_start.translation() = Eigen::Vector3d(o.tool_start_m[0], o.tool_start_m[1], o.tool_start_m[2]);
    k.T_base_tool_start.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // pointing down
    krc = std::make_unique<drivers::SimKrc>(k);
    std::printf("ready: simulated KRC sending to %s:%d every %g ms\n", o.remote_host.c_str(), o.remote_port,
                o.cycle_ms);
  } else if (o.kind == "netft") {
    netft = std::make_unique<drivers::SimNetFt>(o.rate_hz, o.counts_per_force, o.counts_per_torque,
                                                static_cast<std::uint16_t>(o.port));
    netft->set_wrench(Eigen::Vector3d(o.force_N[0], o.force_N[1], o.force_N[2]), Eigen::Vector3d::Zero());
    std::printf("ready: simulated Net F/T on 127.0.0.1:%d\n", netft->port());
  } else if (o.kind == "robotiq") {
    robotiq = std::make_unique<drivers::SimRobotiq>(o.port);
    std::printf("ready: simulated Robotiq 2F-85 (Modbus TCP) on 127.0.0.1:%d\n", robotiq->port());
  } else if (o.kind == "gige") {
    if (!schedule.empty())
      throw std::invalid_argument("peer gige: takes no --fault (stop it with SIGSTOP: the other camera goes on)");
    gige = std::make_unique<drivers::FakeGigECamera>(o.serial);
    std::printf("ready: GigE Vision fake camera %s on lo\n", gige->id().c_str());
  }
  const double ready = monotonic_s();
  double schedule_zero = ready;
  const auto print_schedule = [&] {
    for (const ScheduledFault& f : schedule)
      std::printf("fault %s from %.6f to %.6f s (CLOCK_MONOTONIC)\n", drivers::to_string(f.kind),
                  schedule_zero + f.at_s, schedule_zero + f.at_s + f.duration_s);
    std::fflush(stdout);
  };
  bool schedule_running = !o.schedule_on_sigusr1;
  if (schedule_running) print_schedule();
  std::fflush(stdout);

  const auto set_fault = [&](drivers::PeerFault f) {
    if (krc) krc->set_fault(f);
    if (netft) netft->set_fault(f);
    if (robotiq) robotiq->set_fault(f);
  };
  drivers::PeerFault current = drivers::PeerFault::kNone;
  while (!g_peer_stop.load()) {
    const double now = monotonic_s();
    if (o.duration_s > 0 && now - ready >= o.duration_s) break;
    if (!schedule_running && g_schedule_started.load()) {
      schedule_running = true;
      schedule_zero = now;
      print_schedule();
    }
    drivers::PeerFault wanted = drivers::PeerFault::kNone;
    const double t = now - schedule_zero;
    for (const ScheduledFault& f : schedule)
      if (schedule_running && t >= f.at_s && t < f.at_s + f.duration_s) wanted = f.kind;
    if (wanted != current) set_fault(current = wanted);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (krc) {
    // What the arm was last told, against where it was: a set-point on the measured pose is zero
    // impedance force (the KRC holds the arm there once the remote has gone).
    const Eigen::Vector3d offset = krc->commanded_pose().translation() - krc->pose_when_commanded().translation();
    const Eigen::Matrix<double, 6, 1> K = krc->commanded_stiffness();
    const double spring_N = Eigen::Vector3d(K[0] * offset.x(), K[1] * offset.y(), K[2] * offset.z()).norm();
    std::printf("stopped: last command %.6f m from the measured pose (impedance force %.3f N), mode %s\n",
                offset.norm(), spring_N, krc->mode() == drivers::fri::Mode::kCommand ? "command" : "monitor");
  } else {
    std::printf("stopped\n");
  }
  return 0;
}

}  // namespace

std::function<int()> add_peer_command(CLI::App& app) {
  auto o = std::make_shared<PeerOptions>();
  CLI::App* cmd = app.add_subcommand("peer", "Run one simulated device as a process of its own (dry runs)");
  cmd->footer(
      "The protocol peers of the live session's dry run, each in a process: krc (a KUKA KRC speaking FRI 1.0,\n"
      "sending to --remote-port), netft (an ATI Net F/T speaking RDT on --port), robotiq (a Robotiq 2F-85\n"
      "behind Modbus TCP on --port), gige (a GigE Vision camera on lo; live.yaml's sim-gige cameras with\n"
      "left_id: Aravis-Fake-<serial>). live.yaml then names the real drivers (fri, netft, robotiq) on\n"
      "127.0.0.1. Faults: --fault KIND@START+DURATION (seconds after 'ready'; KIND silent, garbage or\n"
      "closed), repeatable, each printed at start in CLOCK_MONOTONIC seconds; with --schedule-on-sigusr1\n"
      "the seconds count from the SIGUSR1 the peer gets (a test sends it once the session runs); or\n"
      "SIGSTOP/SIGCONT from outside. Runs until SIGINT or SIGTERM, or --duration.");
  cmd->add_option("kind", o->kind, "krc, netft, robotiq or gige")
      ->required()
      ->check(CLI::IsMember({"krc", "netft", "robotiq", "gige"}));
  cmd->add_option("--port", o->port, "netft, robotiq: the port to serve on (0: any free port, printed)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--remote-host", o->remote_host, "krc: the FRI remote's address (a dotted quad)");
  cmd->add_option("--remote-port", o->remote_port, "krc: the FRI remote's port")->check(CLI::Range(1, 65535));
  cmd->add_option("--cycle-ms", o->cycle_ms, "krc: friOpen's cycle [ms], 1..20")->check(CLI::Range(1.0, 20.0));
  cmd->add_option("--tool-start-m", o->tool_start_m, "krc: the tool's start position, base frame [m]")->expected(3);
  cmd->add_option("--rate-hz", o->rate_hz, "netft: the record rate [Hz]")->check(CLI::Range(1.0, 7000.0));
  cmd->add_option("--force-N", o->force_N, "netft: the force the sensor feels, sensor frame [N]")->expected(3);
  cmd->add_option("--counts-per-force", o->counts_per_force, "netft: counts per newton")->check(CLI::Range(1.0, 1e9));
  cmd->add_option("--counts-per-torque", o->counts_per_torque, "netft: counts per newton metre")
      ->check(CLI::Range(1.0, 1e9));
  cmd->add_option("--serial", o->serial, "gige: the camera's serial (its id is Aravis-Fake-<serial>)");
  cmd->add_option("--fault", o->faults, "KIND@START+DURATION, repeatable (krc, netft, robotiq)");
  cmd->add_flag("--schedule-on-sigusr1", o->schedule_on_sigusr1,
                "the --fault seconds count from the SIGUSR1 the peer gets, not from 'ready'");
  cmd->add_option("--duration", o->duration_s, "stop after this long [s] (0: until a signal)")
      ->check(CLI::Range(0.0, 1e6));
  return [o]() {
    g_peer_stop = false;
    std::signal(SIGINT, on_peer_signal);
    std::signal(SIGTERM, on_peer_signal);
    g_schedule_started = false;
    if (o->schedule_on_sigusr1) std::signal(SIGUSR1, on_schedule_signal);
    for (double v : o->tool_start_m)
      if (!std::isfinite(v)) throw std::invalid_argument("--tool-start-m: three finite numbers");
    for (double v : o->force_N)
      if (!std::isfinite(v) || std::abs(v) > 1e4) throw std::invalid_argument("--force-N: three finite numbers");
    return run_peer(*o);
  };
}

}  // namespace vfix::tools
