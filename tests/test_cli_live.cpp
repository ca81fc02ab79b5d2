// The live session end to end against every protocol peer at once (the hardware-in-the-loop dry
// run): a simulated KRC over FRI/UDP, the fake libdhd.so, a simulated Net F/T over RDT,
// a simulated Robotiq behind Modbus TCP, a GigE Vision fake camera on loopback with Aravis's
// Fake_1. vfix devices probes them; vfix teleop --config runs 5 s of the real-time loop on them.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "cli_runner.hpp"
#include "test_files.hpp"

namespace vfix::test {
namespace {

namespace fs = std::filesystem;

std::string dry_run_yaml(const std::string& limits_extra = "",
                         const std::string& arm = "{driver: sim-krc, cycle_ms: 5}") {
  std::ostringstream y;
  y << "task: " << VFIX_DATA_DIR << "/tasks/pick_and_place.yaml\n"
    << "calibration: " << VFIX_DATA_DIR << "/datasets/table_a/calib\n"
    << "duration_s: 5\n"
    << "frames:\n  T_tool_camera: {translation_m: [0.06, 0.0, -0.20], rpy_deg: [0, 0, 90]}\n"
    << "limits:\n  workspace_lo_base_m: [0.25, -0.35, 0.02]\n  workspace_hi_base_m: [0.75, 0.35, 0.45]\n"
    << limits_extra << "devices:\n"
    << "  arm: " << arm << "\n"
    << "  master: {driver: force-dimension, library: " << VFIX_FAKE_DHD << "}\n"
    << "  wrist: {driver: sim-netft}\n"
    << "  gripper: {driver: sim-robotiq}\n"
    << "  cameras: {driver: sim-gige}\n";
  return y.str();
}

TEST(CliLive, DevicesProbesEveryPeerThroughItsDriver) {
  const std::string config = write_temp_file("live_probe.yaml", dry_run_yaml());
  const RunResult r = run_vfix("devices --config " + config);
  EXPECT_EQ(r.status, 0) << r.out;
  for (const char* device :
       {"arm: sim-krc: command mode", "master: force-dimension: handle at", "wrist: sim-netft: force",
        "gripper: sim-robotiq: activated", "cameras: sim-gige: aravis"}) {
    EXPECT_NE(r.out.find(device), std::string::npos) << device << "\n" << r.out;
  }
  EXPECT_EQ(r.out.find("FAILED"), std::string::npos) << r.out;
}

TEST(CliLive, FiveSecondsOnAllProtocolPeersLogAndSummariseLikeTheSimulatedSession) {
  const std::string config = write_temp_file("live_dry_run.yaml", dry_run_yaml());
  const fs::path out = fs::temp_directory_path() / ("vfix_live_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const RunResult r = run_vfix("teleop --config " + config + " --duration 5 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;

  // log.csv: the simulated session's columns at 1 kHz; every commanded force finite and within 12 N.
  std::ifstream log(out / "log.csv");
  std::string line;
  std::getline(log, line);
  EXPECT_EQ(line.rfind("t,phase,x_m,y_m,z_m,", 0), 0u) << line;
  std::size_t rows = 0;
  double largest = 0;
  bool finite = true;
  while (std::getline(log, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string cell;
    int col = 0;
    while (std::getline(ss, cell, ',')) {
      if (col >= 17 && col <= 19) v.push_back(std::stod(cell));
      ++col;
    }
    ASSERT_EQ(col, 31) << line;
    finite = finite && std::isfinite(v[0] + v[1] + v[2]);
    largest = std::max(largest, std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]));
    ++rows;
  }
  EXPECT_GE(rows, 4900u);
  EXPECT_LE(rows, 5100u);
  EXPECT_TRUE(finite);
  EXPECT_LE(largest, 12.0 + 1e-9);

  std::ifstream in(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  EXPECT_EQ(s["stop"], "duration reached");
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  EXPECT_EQ(s["nonfinite_commands"].get<int>(), 0);
  // The simulated KRC's thread is not real-time: a late packet now and then leaves the arm's state
  // older than the 10 ms timeout, and the master force is held at zero for those cycles.
  EXPECT_LT(s["stale_slave_cycles"].get<int>(), 100) << "at most 2 % of the cycles";
  EXPECT_GE(s["tank_master_min_J"].get<double>(), s["tank_H_min_J"].get<double>());
  EXPECT_EQ(s["devices"]["arm"]["mode"].get<int>(), 2) << "FRI command mode throughout";
  EXPECT_GT(s["devices"]["arm"]["received"].get<long>(), 900) << "5 ms cycle";
  EXPECT_EQ(s["devices"]["master"]["errors"].get<long>(), 0);
  EXPECT_GT(s["devices"]["wrist"]["records"].get<long>(), 4000) << "1 kHz";
  // The simulated gripper's Modbus server runs at normal priority beside five real-time threads
  // on two cores: a poll can time out now and then.
  EXPECT_GT(s["devices"]["gripper"]["polls"].get<long>(), 200) << "50 Hz";
  EXPECT_LT(s["devices"]["gripper"]["errors"].get<long>(), s["devices"]["gripper"]["polls"].get<long>() / 2);
  // Perception paces the cameras: the full pipeline on 1292x964 pairs, beside everything else.
  EXPECT_GT(s["devices"]["cameras"]["pairs"].get<long>(), 20);
  EXPECT_GT(s["perception_frames"].get<long>(), 20);
  EXPECT_TRUE(fs::exists(out / "fixtures.csv"));
  fs::remove_all(out);
}

// Ctrl-C in the middle of a session: the loop stops, and what the master was last told is zero
// with forces disabled (read from the fake libdhd's record of every force set).
TEST(CliLive, CtrlCEndsTheSessionAtZeroForce) {
  const std::string config = write_temp_file("live_ctrl_c.yaml", dry_run_yaml());
  const fs::path out = fs::temp_directory_path() / ("vfix_live_int_" + std::to_string(::getpid()));
  const std::string force_file =
      (fs::temp_directory_path() / ("vfix_live_force_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  const pid_t child = fork();
  if (child == 0) {
    setenv("VFIX_FAKE_DHD_FORCE_FILE", force_file.c_str(), 1);
    const std::string o = out.string();
    execl(VFIX_BINARY, VFIX_BINARY, "teleop", "--config", config.c_str(), "--duration", "0", "--out", o.c_str(),
          nullptr);
    _exit(127);
  }
  // The devices open within a few seconds; then the wrist's 8.8 N of gripper weight is fed back.
  bool running = false;
  for (int i = 0; i < 200 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    running = fs::exists(out / "log.csv");
  }
  ASSERT_TRUE(running) << "the session did not start";
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status)) << "ended by its own hand, not killed";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  double record[5] = {1, 1, 1, 0, 1};  // last force x y z, largest so far, enabled
  std::ifstream(force_file, std::ios::binary).read(reinterpret_cast<char*>(record), sizeof record);
  EXPECT_GT(record[3], 5.0) << "the master did feel the gripper's weight";
  EXPECT_EQ(record[0] * record[0] + record[1] * record[1] + record[2] * record[2], 0.0);
  EXPECT_EQ(record[4], 0.0) << "forces disabled";
  std::ifstream in(out / "summary.json");
  ASSERT_TRUE(in.good());
  EXPECT_EQ(nlohmann::json::parse(in)["stop"], "stopped by a signal (Ctrl-C)");
  fs::remove_all(out);
  std::remove(force_file.c_str());
}

TEST(CliLive, RefusesInconsistentLimitsAndNamesTheField) {
  struct Case {
    std::string yaml, expected;
  };
  const std::vector<Case> cases = {
      {dry_run_yaml("  slave_timeout_ms: 5\n"), "slave_timeout_ms: must be at least two FRI cycles"},
      {dry_run_yaml("  max_master_force_N: 20\n"), "max_master_force_N"},
      {dry_run_yaml("  position_scale: -1\n"), "limits.position_scale: must be in (0, 20]"},
      {dry_run_yaml("", "{driver: ethercat}"), "devices.arm.driver: 'ethercat' is not one of"},
      {dry_run_yaml("", "{driver: sim-krc, cycle_ms: 50}"), "cycle_ms: must be within 1..20"},
      {"task: x.yaml\n", "calibration: missing"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string config = write_temp_file("live_bad_" + std::to_string(i) + ".yaml", cases[i].yaml);
    const RunResult r = run_vfix("teleop --config " + config + " --out /tmp/vfix_live_never");
    EXPECT_NE(r.status, 0) << cases[i].expected;
    EXPECT_NE(r.out.find(cases[i].expected), std::string::npos) << "expected '" << cases[i].expected << "' in:\n"
                                                                << r.out;
    EXPECT_NE(r.out.find(config), std::string::npos) << "names the file:\n" << r.out;
  }
}

TEST(CliLive, AMissingDeviceIsNamedBeforeAnythingMoves) {
  std::string yaml = dry_run_yaml();
  const std::string from = "{driver: sim-netft}";
  yaml.replace(yaml.find(from), from.size(), "{driver: netft, host: 127.0.0.1, port: 1}");  // nothing answers
  const std::string config = write_temp_file("live_no_wrist.yaml", yaml);
  const RunResult r = run_vfix("teleop --config " + config + " --duration 1 --out /tmp/vfix_live_never");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("device 'wrist' (netft 127.0.0.1:1)"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace vfix::test
