// Faults injected into the live session's dry run from outside. Every protocol peer runs as a
// process of its own (vfix peer krc|netft|robotiq|gige) and the session reaches it through the
// real driver on loopback (fri, netft, robotiq, Aravis); the master is the fake libdhd.so with its
// fault schedule. Each test stops or garbles one peer mid-session and reads the reaction from
// log.csv and summary.json: the master force zero within 10 ms of a silent arm or master, the
// guidance gone within 0.5 s of silent perception and back after, recovery or a clean stop naming
// the device, no log row lost, summary.json written, the master left at zero force with forces
// disabled and the arm's last set-point on its measured pose. Each prints its figures (FIGURES
// lines) for docs/hardware.md.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <algorithm>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "test_files.hpp"

namespace vfix::test {
namespace {

namespace fs = std::filesystem;

double monotonic_s() {
  timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}
void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// A child process running vfix with stdout and stderr to a file.
struct Child {
  pid_t pid = -1;
  std::string output_path;
  int status = -1;

  static Child start(const std::vector<std::string>& args, const std::string& output_path,
                     const std::vector<std::string>& env = {}) {
    Child c;
    c.output_path = output_path;
    c.pid = fork();
    if (c.pid == 0) {
      for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
      std::FILE* out = std::freopen(output_path.c_str(), "w", stdout);
      if (out) dup2(fileno(stdout), STDERR_FILENO);
      std::vector<char*> argv{const_cast<char*>(VFIX_BINARY)};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(VFIX_BINARY, argv.data());
      _exit(127);
    }
    return c;
  }
  std::string output() const {
    std::ifstream in(output_path);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  bool wait_for_output(const std::string& text, double timeout_s) const {
    for (double t = 0; t < timeout_s; t += 0.02) {
      if (output().find(text) != std::string::npos) return true;
      sleep_s(0.02);
    }
    return false;
  }
  void signal(int sig) const { kill(pid, sig); }
  int wait() {
    if (pid > 0 && waitpid(pid, &status, 0) == pid) pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  void stop() {
    if (pid <= 0) return;
    kill(pid, SIGCONT);
    kill(pid, SIGTERM);
    wait();
  }
};

struct Row {
  double t, F_cmd_N, slave_age_s, guidance_weight, fixtures_age_s;
  bool slave_fresh, master_valid;
};

struct Outcome {
  int exit_status = -1;
  std::string session_output, krc_output;
  nlohmann::json summary;
  std::vector<Row> rows;
  double t0 = 0;                           // the log's zero, CLOCK_MONOTONIC
  double force_file[5] = {1, 1, 1, 0, 1};  // the fake libdhd's last force x y z, largest, enabled
};

// The dry run: the four peers as processes, then vfix teleop --config on them; `inject` runs
// once the session is running, with the peers and the session's pid.
struct DryRun {
  fs::path dir;
  int base_port;
  std::vector<std::string> krc_faults, netft_faults, robotiq_faults;
  std::string dhd_faults;
  double duration_s = 6;
  Child krc, netft, robotiq, gige, session;

  DryRun() {
    dir = fs::temp_directory_path() / ("vfix_faults_" + std::to_string(::getpid()) + "_" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    // Below Linux's ephemeral range (32768-60999), where another test's client socket can hold
    // the port the peer is about to bind.
    base_port = 20000 + static_cast<int>(::getpid() % 1000) * 8;
  }
  ~DryRun() {
    for (Child* c : {&session, &krc, &netft, &robotiq, &gige}) c->stop();
    if (!std::getenv("VFIX_KEEP_FAULT_RUNS")) fs::remove_all(dir);
  }

  std::string live_yaml() const {
    std::ostringstream y;
    y << "task: " << VFIX_DATA_DIR << "/tasks/pick_and_place.yaml\n"
      << "calibration: " << VFIX_DATA_DIR << "/datasets/table_a/calib\n"
      << "duration_s: " << duration_s << "\n"
      << "frames:\n  T_tool_camera: {translation_m: [0.06, 0.0, -0.20], rpy_deg: [0, 0, 90]}\n"
      << "limits:\n  workspace_lo_base_m: [0.25, -0.35, 0.02]\n  workspace_hi_base_m: [0.75, 0.35, 0.45]\n"
      << "devices:\n"
      << "  arm: {driver: fri, port: " << base_port << ", cycle_ms: 5}\n"
      << "  master: {driver: force-dimension, library: " << VFIX_FAKE_DHD << "}\n"
      << "  wrist: {driver: netft, host: 127.0.0.1, port: " << base_port + 1 << "}\n"
      << "  gripper: {driver: robotiq, host: 127.0.0.1, port: " << base_port + 2 << "}\n"
      << "  cameras: {driver: sim-gige, left_id: Aravis-Fake-VFIX_PEER}\n";
    return y.str();
  }

  // The fault schedules count from the session's start ("running for": the arm in command mode),
  // not from the peers' 'ready': a loaded machine can take seconds to get there.
  static std::vector<std::string> with_faults(std::vector<std::string> args, const std::vector<std::string>& faults) {
    args.push_back("--schedule-on-sigusr1");
    for (const std::string& f : faults) {
      args.push_back("--fault");
      args.push_back(f);
    }
    return args;
  }

  template <class Inject>
  Outcome run(Inject&& inject) {
    krc = Child::start(with_faults({"peer", "krc", "--remote-port", std::to_string(base_port)}, krc_faults),
                       (dir / "krc.txt").string());
    netft = Child::start(with_faults({"peer", "netft", "--port", std::to_string(base_port + 1)}, netft_faults),
                         (dir / "netft.txt").string());
    robotiq = Child::start(with_faults({"peer", "robotiq", "--port", std::to_string(base_port + 2)}, robotiq_faults),
                           (dir / "robotiq.txt").string());
    gige = Child::start({"peer", "gige", "--serial", "VFIX_PEER"}, (dir / "gige.txt").string());
    for (const Child* c : {&krc, &netft, &robotiq, &gige}) EXPECT_TRUE(c->wait_for_output("ready:", 10)) << c->output();
    const std::string config = (dir / "live.yaml").string();
    std::ofstream(config) << live_yaml();
    const std::string force_file = (dir / "force.bin").string();
    std::vector<std::string> env{"VFIX_FAKE_DHD_FORCE_FILE=" + force_file};
    if (!dhd_faults.empty()) env.push_back("VFIX_FAKE_DHD_FAULTS=" + dhd_faults);
    session = Child::start({"teleop", "--config", config, "--out", (dir / "out").string()},
                           (dir / "session.txt").string(), env);
    EXPECT_TRUE(session.wait_for_output("running for", 20)) << session.output();
    for (const Child* c : {&krc, &netft, &robotiq}) c->signal(SIGUSR1);
    inject(*this);
    Outcome o;
    o.exit_status = session.wait();
    o.session_output = session.output();
    krc.stop();
    o.krc_output = krc.output();
    std::ifstream summary(dir / "out" / "summary.json");
    if (summary) o.summary = nlohmann::json::parse(summary);
    if (o.summary.contains("t0_monotonic_s")) o.t0 = o.summary["t0_monotonic_s"].get<double>();
    std::ifstream(force_file, std::ios::binary).read(reinterpret_cast<char*>(o.force_file), sizeof o.force_file);
    std::ifstream log(dir / "out" / "log.csv");
    std::string line;
    std::getline(log, line);
    while (std::getline(log, line)) {
      std::vector<std::string> c;
      std::stringstream ss(line);
      for (std::string cell; std::getline(ss, cell, ',');) c.push_back(cell);
      if (c.size() != 31) {
        ADD_FAILURE() << "log row of " << c.size() << " cells: " << line;
        break;
      }
      const auto number = [&](int k) { return std::strtod(c[k].c_str(), nullptr); };  // denormals too
      const double fx = number(17), fy = number(18), fz = number(19);
      o.rows.push_back({number(0), std::sqrt(fx * fx + fy * fy + fz * fz), number(26), number(29), number(30),
                        c[27] == "1", c[28] == "1"});
    }
    return o;
  }
};

// What every run must show, whatever its fault.
void expect_clean_books(const Outcome& o) {
  ASSERT_FALSE(o.summary.is_null()) << "summary.json written\n" << o.session_output;
  EXPECT_EQ(o.summary["log"]["rows_dropped"].get<long>(), 0);
  EXPECT_EQ(o.summary["log"]["rows_written"].get<std::size_t>(), o.rows.size()) << "every row in log.csv";
  EXPECT_EQ(o.summary["nonfinite_commands"].get<long>(), 0);
  EXPECT_TRUE(o.summary["energy"]["passive"].get<bool>());
  for (const Row& r : o.rows) ASSERT_LE(r.F_cmd_N, 12.0 + 1e-9) << "at t = " << r.t;
  EXPECT_EQ(o.force_file[0] * o.force_file[0] + o.force_file[1] * o.force_file[1] + o.force_file[2] * o.force_file[2],
            0.0)
      << "the master's last force";
  EXPECT_EQ(o.force_file[4], 0.0) << "the master's forces disabled at the end";
  EXPECT_NE(o.krc_output.find("impedance force 0.000 N"), std::string::npos)
      << "the arm's last set-point on its measured pose\n"
      << o.krc_output;
}

// The log's time of a CLOCK_MONOTONIC instant.
double log_time(const Outcome& o, double monotonic) { return monotonic - o.t0; }

// Seconds from `from_t` (log time) to the first row at or after it with zero master force.
double zero_force_after(const Outcome& o, double from_t) {
  for (const Row& r : o.rows)
    if (r.t >= from_t && r.F_cmd_N == 0) return r.t - from_t;
  return 1e9;
}

// Seconds from the arm's first missed packet (one FRI cycle after the last one the loop saw before
// `from_t`'s silence) to zero master force.
double zero_force_after_missed_packet(const Outcome& o, double from_t, double cycle_s = 0.005) {
  const double zero_at = from_t + zero_force_after(o, from_t);
  double last_packet = -1;
  for (const Row& r : o.rows)
    if (r.t <= zero_at && r.slave_age_s < 0.0015) last_packet = r.t - r.slave_age_s;
  return zero_at - (last_packet + cycle_s);
}

// The largest age of the arm's state at which a force still went to the master.
double max_arm_age_with_force(const Outcome& o) {
  double worst = 0;
  for (const Row& r : o.rows)
    if (r.F_cmd_N > 0) worst = std::max(worst, r.slave_age_s);
  return worst;
}

// The force comes back after `t`: the gripper's weight fed back again.
bool force_after(const Outcome& o, double t) {
  for (const Row& r : o.rows)
    if (r.t > t && r.F_cmd_N > 1.0) return true;
  return false;
}

double stop_peer_for(Child& peer, double seconds) {
  const double at = monotonic_s();
  peer.signal(SIGSTOP);
  sleep_s(seconds);
  peer.signal(SIGCONT);
  return at;
}

// A dry run of `duration_s` in which `peer` is stopped for `for_s` once the loop has run `at_s`;
// the stop's CLOCK_MONOTONIC time goes to *stopped_at.
Outcome stop_mid_session(Child DryRun::*peer, double at_s, double for_s, double duration_s, double* stopped_at) {
  DryRun run;
  run.duration_s = duration_s;
  return run.run([&](DryRun& r) {
    sleep_s(at_s);
    *stopped_at = stop_peer_for(r.*peer, for_s);
  });
}

void print_figures(const std::string& fault, const std::string& figures) {
  std::printf("FIGURES %s: %s\n", fault.c_str(), figures.c_str());
}

TEST(LiveFaults, ArmStoppedFor300msZeroesTheMasterForceAndRecovers) {
  double stopped_at = 0;
  const Outcome o = stop_mid_session(&DryRun::krc, 2.5, 0.3, 6, &stopped_at);
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0) << o.session_output;
  EXPECT_EQ(o.summary["stop"], "duration reached");
  const double zero_after = zero_force_after(o, log_time(o, stopped_at));
  const double zero_after_missed = zero_force_after_missed_packet(o, log_time(o, stopped_at));
  EXPECT_LE(zero_after_missed, 0.010);
  EXPECT_LE(zero_after, 0.012) << "10 ms timeout, up to 2 ms for the loop to see the last packet and act";
  EXPECT_LE(max_arm_age_with_force(o), 0.010 + 0.0011);
  EXPECT_TRUE(force_after(o, log_time(o, stopped_at) + 0.5)) << "feedback again after the pause";
  // A busy machine can add a spell of its own (an FRI packet late beyond the 10 ms timeout).
  EXPECT_GE(o.summary["faults"]["arm_silent_spells"].get<int>(), 1);
  EXPECT_NEAR(o.summary["faults"]["arm_silent_longest_s"].get<double>(), 0.3, 0.05);
  print_figures("arm SIGSTOP 0.3 s", "force zero " + std::to_string(1000 * zero_after_missed) +
                                         " ms after the first missed packet (" + std::to_string(1000 * zero_after) +
                                         " ms after SIGSTOP), " + "largest arm age with force " +
                                         std::to_string(1000 * max_arm_age_with_force(o)) + " ms; recovered");
}

TEST(LiveFaults, ArmStoppedFor2sEndsTheSessionNamingTheArm) {
  double stopped_at = 0;
  const Outcome o = stop_mid_session(&DryRun::krc, 2.0, 2.0, 10, &stopped_at);
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 1);
  EXPECT_EQ(o.summary["stop"], "fault: the arm stopped answering for 1 s");
  EXPECT_NE(o.session_output.find("stopped answering"), std::string::npos) << o.session_output;
  const double zero_after = zero_force_after(o, log_time(o, stopped_at));
  const double zero_after_missed = zero_force_after_missed_packet(o, log_time(o, stopped_at));
  EXPECT_LE(zero_after_missed, 0.010);
  EXPECT_LE(zero_after, 0.012);
  EXPECT_LE(max_arm_age_with_force(o), 0.010 + 0.0011);
  const double ended = o.rows.back().t - log_time(o, stopped_at);
  EXPECT_NEAR(ended, 1.0, 0.03) << "the session ends 1 s into the silence";
  print_figures("arm SIGSTOP 2 s", "force zero " + std::to_string(1000 * zero_after_missed) +
                                       " ms after the first missed packet; " + "session ended " +
                                       std::to_string(ended) +
                                       " s into the silence: " + o.summary["stop"].get<std::string>());
}

TEST(LiveFaults, ArmGarbageAndClosedSocketDropFriCommandModeAndTheSessionWaitsForIt) {
  DryRun run;
  run.duration_s = 8;
  run.krc_faults = {"garbage@2.5+0.3", "closed@5+0.3"};
  const Outcome o = run.run([](DryRun&) {});
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0) << o.session_output;
  EXPECT_EQ(o.summary["stop"], "duration reached");
  EXPECT_LE(max_arm_age_with_force(o), 0.010 + 0.0011);
  // Both 0.3 s faults cost the KRC its PERFECT link: it drops to monitor mode and comes back once
  // the last 100 cycles were answered; meanwhile the master force is zero.
  EXPECT_GE(o.summary["faults"]["arm_not_following_spells"].get<int>(), 2);
  EXPECT_GT(o.summary["devices"]["arm"]["received"].get<long>(), 800);
  for (const Row& r : o.rows) {
    if (!r.slave_fresh) {
      ASSERT_EQ(r.F_cmd_N, 0.0) << "at t = " << r.t;
    }
  }
  EXPECT_TRUE(force_after(o, 6.5)) << "feedback after the KRC came back on a new port";
  print_figures("arm garbage 0.3 s, socket closed 0.3 s",
                "arm out of command mode " +
                    std::to_string(o.summary["faults"]["arm_not_following_longest_s"].get<double>()) +
                    " s at most, master force zero meanwhile; recovered");
}

TEST(LiveFaults, WristSensorStoppedGarbledOrRestartedIsRiddenThrough) {
  DryRun run;
  run.duration_s = 9;
  run.netft_faults = {"garbage@4+0.3", "closed@6+0.3"};
  double stopped_at = 0;
  const Outcome o = run.run([&](DryRun& r) {
    sleep_s(1.5);
    stopped_at = stop_peer_for(r.netft, 0.3);
  });
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0) << o.session_output;
  EXPECT_EQ(o.summary["stop"], "duration reached");
  EXPECT_LE(zero_force_after(o, log_time(o, stopped_at)), 0.012);
  EXPECT_LE(max_arm_age_with_force(o), 0.010 + 0.0011);
  EXPECT_GE(o.summary["faults"]["arm_silent_spells"].get<int>(), 3);
  EXPECT_LT(o.summary["faults"]["arm_silent_longest_s"].get<double>(), 1.0);
  EXPECT_TRUE(force_after(o, 7.0)) << "the restarted sensor streams again";
  print_figures("wrist SIGSTOP 0.3 s, garbage 0.3 s, restart 0.3 s",
                "longest silence " + std::to_string(o.summary["faults"]["arm_silent_longest_s"].get<double>()) +
                    " s, force zero within " + std::to_string(1000 * zero_force_after(o, log_time(o, stopped_at))) +
                    " ms; recovered");
}

TEST(LiveFaults, WristSensorStoppedFor2sEndsTheSessionNamingIt) {
  double stopped_at = 0;
  const Outcome o = stop_mid_session(&DryRun::netft, 2.0, 2.0, 10, &stopped_at);
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 1);
  EXPECT_EQ(o.summary["stop"], "fault: the wrist sensor stopped answering for 1 s");
  const double zero_after = zero_force_after(o, log_time(o, stopped_at));
  EXPECT_LE(zero_after, 0.010);
  EXPECT_NEAR(o.rows.back().t - log_time(o, stopped_at), 1.0, 0.03);
  print_figures("wrist SIGSTOP 2 s", "force zero " + std::to_string(1000 * zero_after) + " ms after the stop; " +
                                         o.summary["stop"].get<std::string>());
}

TEST(LiveFaults, GripperStoppedGarbledOrClosedIsReconnected) {
  DryRun run;
  run.duration_s = 11;
  run.robotiq_faults = {"garbage@4+1", "closed@6+1"};  // after the SIGSTOPs
  const Outcome o = run.run([&](DryRun& r) {
    sleep_s(0.5);
    stop_peer_for(r.robotiq, 0.3);
    sleep_s(0.5);
    stop_peer_for(r.robotiq, 2.0);
  });
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0) << o.session_output;
  EXPECT_EQ(o.summary["stop"], "duration reached");
  const nlohmann::json& g = o.summary["devices"]["gripper"];
  EXPECT_GT(g["errors"].get<long>(), 50) << "4.3 s of faults at 50 Hz";
  EXPECT_GE(g["reconnects"].get<long>(), 1) << "after the closed connection";
  // Polled again after the last fault: 2 s at 50 Hz, most of them answered.
  EXPECT_GT(g["polls"].get<long>() - g["errors"].get<long>(), 100);
  print_figures("gripper SIGSTOP 0.3 s and 2 s, garbage 1 s, closed 1 s",
                std::to_string(g["errors"].get<long>()) + " failed polls of " + std::to_string(g["polls"].get<long>()) +
                    ", " + std::to_string(g["reconnects"].get<long>()) + " reconnects; session ran to the end");
}

TEST(LiveFaults, OneCameraStoppedFadesTheGuidanceWithinHalfASecondAndItComesBack) {
  DryRun run;
  run.duration_s = 9;
  double stopped_at = 0;
  const Outcome o = run.run([&](DryRun& r) {
    sleep_s(2.5);
    stopped_at = stop_peer_for(r.gige, 2.0);
    sleep_s(1.0);
    // Then frames dropped: the camera stopped for 100 ms every 200 ms, for 2 s.
    for (int i = 0; i < 10; ++i) {
      stop_peer_for(r.gige, 0.1);
      sleep_s(0.1);
    }
  });
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0) << o.session_output;
  EXPECT_EQ(o.summary["stop"], "duration reached");
  const double t_stop = log_time(o, stopped_at);
  double gone_after = 1e9, gone_age = 0, last_set_after = 0, back_after = 1e9, largest_step = 0;
  std::string steepest_at;
  for (std::size_t k = 1; k < o.rows.size(); ++k) {
    const Row& r = o.rows[k];
    // The fade follows the age of the last FixtureSet: never above full-to-0.1 s-then-down-to-0-at-
    // 0.5 s, nothing from 0.5 s; and the weight rises no faster than its 0.4 s ramp.
    const double fade = std::clamp(1.0 - (r.fixtures_age_s - 0.1) / 0.4, 0.0, 1.0);
    ASSERT_LE(r.guidance_weight, fade + 1e-9) << "at t = " << r.t;
    if (r.fixtures_age_s > 0.5 + 1e-6) {
      ASSERT_EQ(r.guidance_weight, 0.0) << "at t = " << r.t;
    }
    {
      // Nothing jumps, either way: at most 1 per 0.4 s over however long the step between two rows was.
      const double dt = r.t - o.rows[k - 1].t;
      const double step = std::abs(o.rows[k - 1].guidance_weight - r.guidance_weight) / dt;
      if (step > largest_step) {
        largest_step = step;
        steepest_at = "from t = " + std::to_string(o.rows[k - 1].t) + " (weight " +
                      std::to_string(o.rows[k - 1].guidance_weight) + ", age " +
                      std::to_string(o.rows[k - 1].fixtures_age_s) + ") to t = " + std::to_string(r.t) + " (weight " +
                      std::to_string(r.guidance_weight) + ", age " + std::to_string(r.fixtures_age_s) + ")";
      }
    }
    if (r.t >= t_stop && r.t < t_stop + 2.0) {
      if (r.fixtures_age_s < 0.0015) last_set_after = r.t - t_stop;  // a frame still in flight at the stop
    }
    if (r.t >= t_stop && r.guidance_weight == 0 && gone_after > 1e8) {
      gone_after = r.t - t_stop;
      gone_age = r.fixtures_age_s;
    }
    if (r.t >= t_stop + 2.0 && r.guidance_weight == 1 && back_after > 1e8) back_after = r.t - t_stop - 2.0;
  }
  EXPECT_LE(gone_age, 0.5 + 0.0011) << "gone within 0.5 s of the last FixtureSet";
  // A pair taken before the stop is still being processed (0.2-0.55 s a frame beside four peers,
  // up to 1.2 s seen with the rest of the test suite beside it): the fade runs from that last set.
  EXPECT_LT(last_set_after, 2.0) << "the last FixtureSet came from a pair taken before the stop";
  EXPECT_LE(gone_after, last_set_after + 0.5 + 0.01) << "gone within 0.5 s of the last FixtureSet";
  EXPECT_LE(largest_step, 1.0 / 0.4 + 1e-3)
      << "nothing jumps: the weight moves at most 1 per 0.4 s; steepest " << steepest_at;
  EXPECT_LT(back_after, 1.5) << "full guidance again once pairs come (a frame's time, then the 0.4 s ramp)";
  EXPECT_GE(o.summary["faults"]["camera_gaps"].get<int>(), 1);
  EXPECT_GT(o.summary["devices"]["cameras"]["unpaired"].get<long>(), 0) << "frames of one camera only";
  EXPECT_GT(o.summary["perception_frames"].get<long>(), 10);
  print_figures("one camera SIGSTOP 2 s, then 100 ms of every 200 ms for 2 s",
                "guidance 0 " + std::to_string(gone_age) + " s after the last FixtureSet (" +
                    std::to_string(gone_after) + " s after SIGSTOP, the last set " + std::to_string(last_set_after) +
                    " s after it), back " + std::to_string(back_after) + " s after SIGCONT, " +
                    std::to_string(o.summary["faults"]["camera_gaps"].get<int>()) + " gaps, " +
                    std::to_string(o.summary["devices"]["cameras"]["unpaired"].get<long>()) + " unpaired frames");
}

// The fake libdhd's fault windows, from what it printed (CLOCK_MONOTONIC).
std::vector<std::pair<double, double>> dhd_windows(const std::string& output, const std::string& kind) {
  std::vector<std::pair<double, double>> w;
  std::stringstream ss(output);
  for (std::string line; std::getline(ss, line);) {
    double from = 0, to = 0;
    if (std::sscanf(line.c_str(), ("fake libdhd: " + kind + " from %lf to %lf").c_str(), &from, &to) == 2)
      w.emplace_back(from, to);
  }
  return w;
}

TEST(LiveFaults, MasterErrorsZeroTheForceAndAFrozenMasterEndsTheSession) {
  DryRun run;
  run.duration_s = 12;
  // Seconds after the session's dhdOpen: devices open, the loop starts about a second later.
  run.dhd_faults = "error@3+0.3,frozen@5+2";
  const Outcome o = run.run([](DryRun&) {});
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 1);
  EXPECT_EQ(o.summary["stop"], "fault: the master stopped answering for 1 s");
  const auto errors = dhd_windows(o.session_output, "error"), frozen = dhd_windows(o.session_output, "frozen");
  ASSERT_EQ(errors.size(), 1u) << o.session_output;
  ASSERT_EQ(frozen.size(), 1u);
  const double error_zero = zero_force_after(o, log_time(o, errors[0].first));
  const double frozen_zero = zero_force_after(o, log_time(o, frozen[0].first));
  EXPECT_LE(error_zero, 0.011);
  EXPECT_LE(frozen_zero, 0.011);
  for (const Row& r : o.rows) {
    if (!r.master_valid) {
      ASSERT_EQ(r.F_cmd_N, 0.0) << "at t = " << r.t;
    }
  }
  EXPECT_TRUE(force_after(o, log_time(o, errors[0].second) + 0.2)) << "the master answers again after the errors";
  EXPECT_NEAR(o.rows.back().t - log_time(o, frozen[0].first), 1.0, 0.05);
  EXPECT_GT(o.summary["devices"]["master"]["errors"].get<long>(), 100) << "0.3 s of errors at 2 kHz";
  print_figures("master SDK errors 0.3 s, frozen 2 s",
                "force zero " + std::to_string(1000 * error_zero) + " ms after the errors began and " +
                    std::to_string(1000 * frozen_zero) + " ms after the freeze; recovered from the errors, " +
                    o.summary["stop"].get<std::string>());
}

TEST(LiveFaults, SigtermEndsTheSessionWithItsSummaryAtZeroForce) {
  DryRun run;
  run.duration_s = 30;
  const Outcome o = run.run([](DryRun& r) {
    sleep_s(2.0);
    r.session.signal(SIGTERM);
  });
  expect_clean_books(o);
  EXPECT_EQ(o.exit_status, 0);
  EXPECT_EQ(o.summary["stop"], "stopped by a signal (SIGTERM or SIGHUP)");
  EXPECT_LT(o.rows.back().t, 5.0);
}

TEST(LiveFaults, ADeviceMissingAtStartStillWritesTheSummary) {
  DryRun run;
  run.duration_s = 5;
  // The arm's KRC sends to a port nobody listens on: the session's FRI socket hears nothing.
  run.base_port += 4;
  const fs::path out = run.dir / "out";
  std::ofstream(run.dir / "live.yaml") << run.live_yaml();
  Child session = Child::start({"teleop", "--config", (run.dir / "live.yaml").string(), "--out", out.string()},
                               (run.dir / "session.txt").string());
  EXPECT_EQ(session.wait(), 1);
  std::ifstream in(out / "summary.json");
  ASSERT_TRUE(in.good()) << session.output();
  const nlohmann::json s = nlohmann::json::parse(in);
  EXPECT_NE(s["stop"].get<std::string>().find("device 'arm' (fri port"), std::string::npos) << s.dump();
  EXPECT_NE(s["stop"].get<std::string>().find("no measurement packet within 1 s"), std::string::npos) << s.dump();
}

}  // namespace
}  // namespace vfix::test
