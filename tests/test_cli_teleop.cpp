// The simulated teleoperation session end to end: vfix teleop --sim --lockstep, its logs and
// summary; passivity recomputed here from the logged forces and positions.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>
#include <thread>

#include "cli_runner.hpp"
#include "test_files.hpp"

namespace vfix::test {
namespace {

namespace fs = std::filesystem;

fs::path out_dir(const std::string& name) {
  return fs::temp_directory_path() / ("vfix_teleop_" + name + "_" + std::to_string(::getpid()));
}

nlohmann::json summary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return nlohmann::json::parse(in);
}

struct LogFigures {
  std::size_t rows = 0;
  double max_net_to_operator_J = 0;
  bool finite = true;
  bool held_phase_seen = false;
  double largest_force_N = 0;
};

// Reads log.csv: checks the header, sums F_cmd(k-1) . (x_m(k) - x_m(k-1)).
LogFigures read_log(const fs::path& dir) {
  std::ifstream in(dir / "log.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "t,phase,x_m,y_m,z_m,vx_m,vy_m,vz_m,x_s,y_s,z_s,fx_vf,fy_vf,fz_vf,fx_fb,fy_fb,fz_fb,fx_cmd,fy_cmd,fz_cmd,"
            "fx_ext,fy_ext,fz_ext,tank_master,tank_slave,gripper,slave_age_s,slave_fresh,master_valid,guidance_weight,"
            "fixtures_age_s");
  LogFigures f;
  double prev_x[3] = {0, 0, 0}, prev_F[3] = {0, 0, 0}, net = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() != 31) {
      ADD_FAILURE() << "log row with " << cells.size() << " cells: " << line;
      break;
    }
    f.held_phase_seen = f.held_phase_seen || cells[1].rfind("holding:", 0) == 0;
    const double x[3] = {std::stod(cells[2]), std::stod(cells[3]), std::stod(cells[4])};
    const double F[3] = {std::stod(cells[17]), std::stod(cells[18]), std::stod(cells[19])};
    f.finite = f.finite && std::isfinite(x[0] + x[1] + x[2] + F[0] + F[1] + F[2]);
    f.largest_force_N = std::max(f.largest_force_N, std::sqrt(F[0] * F[0] + F[1] * F[1] + F[2] * F[2]));
    if (f.rows > 0) {
      for (int i = 0; i < 3; ++i) net += prev_F[i] * (x[i] - prev_x[i]);
      f.max_net_to_operator_J = std::max(f.max_net_to_operator_J, net);
    }
    for (int i = 0; i < 3; ++i) {
      prev_x[i] = x[i];
      prev_F[i] = F[i];
    }
    ++f.rows;
  }
  return f;
}

// The regression tests below run the oracle operator (told the true positions): its trajectories
// are repeatable whatever the human model becomes.

// The paper's outcome: attraction to all bolts at start, roles switched at grasp, the bolt in the
// hole, guidance small next to the wrist force, tanks above H_min, passive by the log.
TEST(CliTeleop, PickAndPlaceWithFixturesSucceedsAsInThePaper) {
  const fs::path dir = out_dir("paper");
  const RunResult r = run_vfix("teleop --sim --lockstep --operator oracle --seed 2 --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("success: yes"), std::string::npos) << r.out;
  const nlohmann::json s = summary(dir);
  EXPECT_TRUE(s["success"].get<bool>());
  // Where the bolt ended: in the hole (7.5 mm radius in this world), down past the rim, upright.
  EXPECT_LT(s["target_end"]["off_axis_m"].get<double>(), 0.008);
  EXPECT_GT(s["target_end"]["below_rim_m"].get<double>(), 0.005);
  EXPECT_LT(s["target_end"]["tilt_deg"].get<double>(), 18.0);
  EXPECT_NE(r.out.find("target_end: "), std::string::npos) << r.out;
  EXPECT_TRUE(s["roles_free_ok"].get<bool>()) << "all bolts attract at start";
  EXPECT_TRUE(s["roles_holding_ok"].get<bool>()) << "at grasp the others repel and the fixture attracts";
  EXPECT_GT(s["holding_phase_at_s"].get<double>(), 0.0);
  EXPECT_NEAR(s["holding_phase_at_s"].get<double>(), s["grasp_time_s"].get<double>(), 0.5) << "vfix saw the grasp";
  EXPECT_LE(s["vf_to_ext_ratio"].get<double>(), 0.10);
  EXPECT_GT(s["max_F_vf_holding_N"].get<double>(), 0.05) << "guidance was felt while holding";
  EXPECT_EQ(s["wrist"], "untared") << "no delay: the paper's wrist";
  EXPECT_GT(s["median_F_ext_holding_N"].get<double>(), 8.0) << "the untared sensor carries the gripper";
  EXPECT_GE(s["tank_master_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 1e-9);
  EXPECT_GE(s["tank_slave_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 1e-9);
  EXPECT_EQ(s["nonfinite_commands"].get<int>(), 0);

  const LogFigures log = read_log(dir);
  EXPECT_GT(log.rows, 5000u);
  EXPECT_TRUE(log.finite);
  EXPECT_TRUE(log.held_phase_seen);
  EXPECT_LE(log.largest_force_N, 12.0 + 1e-6) << "the Omega 7's limit";
  EXPECT_LE(log.max_net_to_operator_J, s["energy"]["initial_tanks_J"].get<double>());
  EXPECT_NEAR(log.max_net_to_operator_J, s["energy"]["max_net_to_operator_J"].get<double>(), 1e-3);

  for (const char* plot : {"path.png", "forces.png", "force_magnitude.png", "tanks.png"}) {
    EXPECT_GT(fs::file_size(dir / "plots" / plot), 10000u) << plot;
  }
  std::ifstream fixtures(dir / "fixtures.csv");
  std::string header, first;
  std::getline(fixtures, header);
  std::getline(fixtures, first);
  EXPECT_EQ(header, "stamp,version,track_id,class,x,y,z,role_free,role_holding");
  EXPECT_FALSE(first.empty()) << "perception published fixtures";
  fs::remove_all(dir);
}

// The hardest channel: 100 ms delay and 10 % loss each way. Passivity is what must hold
// (recomputed from the log); the camera runs at 10 Hz to keep the test short.
// Under delay and loss: passivity from the log (the net energy delivered to the operator never
// exceeds both tanks' initial budget), finite forces within the device limit, a channel that only
// loses energy, and both tanks at or above H_min, with no cycle breaking the acceleration bound that makes it exact.
TEST(CliTeleop, PassiveUnderDelayAndLossWithTheTanksAboveHMin) {
  const fs::path dir = out_dir("delay");
  const RunResult r = run_vfix(
      "teleop --sim --lockstep --operator oracle --seed 2 --delay-ms 100 --loss 0.1 --camera-hz 10 --no-plots --out " +
      dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json s = summary(dir);
  // Delayed: the wrist is tared at the start, so what it feeds back while holding is the bolt's
  // weight and contacts (a few tenths of a newton), not the gripper's 8.8 N.
  EXPECT_EQ(s["wrist"], "tared");
  EXPECT_LT(s["median_F_ext_holding_N"].get<double>(), 1.0);
  const LogFigures log = read_log(dir);
  EXPECT_TRUE(log.finite);
  EXPECT_LE(log.largest_force_N, 12.0 + 1e-6);
  EXPECT_LE(log.max_net_to_operator_J, s["energy"]["initial_tanks_J"].get<double>());
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  EXPECT_LE(s["energy"]["channel_received_J"].get<double>(), s["energy"]["channel_sent_J"].get<double>() + 1e-9)
      << "delay and loss can only lose energy";
  EXPECT_EQ(s["tank_overdrawn_cycles"]["master"].get<long>(), 0);
  EXPECT_EQ(s["tank_overdrawn_cycles"]["slave"].get<long>(), 0);
  EXPECT_GE(s["tank_master_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 1e-9);
  EXPECT_GE(s["tank_slave_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 1e-9);
  fs::remove_all(dir);
}

TEST(CliTeleop, WithoutFixturesAndPositionPositionTheTaskIsStillDone) {
  const fs::path dir = out_dir("pp");
  const RunResult r = run_vfix(
      "teleop --sim --lockstep --operator oracle --seed 3 --no-fixtures --scheme position-position --no-plots --out " +
      dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json s = summary(dir);
  EXPECT_TRUE(s["success"].get<bool>()) << r.out;
  EXPECT_EQ(s["scheme"], "position-position");
  EXPECT_EQ(s["max_F_vf_holding_N"].get<double>(), 0.0) << "no guidance without fixtures";
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  EXPECT_LE(read_log(dir).max_net_to_operator_J, s["energy"]["initial_tanks_J"].get<double>());
  fs::remove_all(dir);
}

TEST(CliTeleop, ARecordedOperatorTrajectoryIsReplayed) {
  // Hold still, push the handle 2 cm away from the operator (tool forward and down in the view),
  // close the gripper, come back.
  const std::string csv = write_temp_file("operator.csv",
                                          "t,x,y,z,gripper\n0,0,0,0,0\n0.5,0,0,0,0\n1.5,-0.02,0,0,0\n2.0,-0.02,0,0,1\n"
                                          "2.5,0,0,0,1\n");
  const fs::path dir = out_dir("replay");
  const RunResult r = run_vfix("teleop --sim --lockstep --no-fixtures --no-plots --operator-trajectory " + csv +
                               " --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(dir / "log.csv");
  std::string line;
  std::getline(in, line);
  double most_away = 0, last_gripper = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> c;
    while (std::getline(ss, cell, ',')) c.push_back(cell);
    most_away = std::min(most_away, std::stod(c[2]));
    last_gripper = std::stod(c[25]);
  }
  EXPECT_LT(most_away, -0.015) << "the hand pushed the handle along x";
  EXPECT_NEAR(last_gripper, 1.0, 1e-9);
  fs::remove_all(dir);
}

// The default operator is the human model: it sees only the left image (its beliefs are off the
// truth by a person's errors), and with the fixtures it still does the task, passively.
TEST(CliTeleop, TheHumanOperatorModelDoesTheTaskFromTheImageAlone) {
  const fs::path dir = out_dir("human");
  const RunResult r = run_vfix("teleop --sim --lockstep --seed 2 --no-plots --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json s = summary(dir);
  EXPECT_EQ(s["operator"], "human");
  EXPECT_TRUE(s["success"].get<bool>()) << r.out;
  EXPECT_GE(s["grasp_attempts"].get<int>(), 1);
  EXPECT_GE(s["place_attempts"].get<int>(), 1);
  const nlohmann::json& judged = s["lowerings_judged"];
  EXPECT_EQ(judged["by_feel"].get<int>() + judged["by_look"].get<int>() + judged["nothing_in_view"].get<int>(),
            s["place_attempts"].get<int>())
      << "each lowering judged once: " << judged.dump();
  // Its belief of the bolt's head when it closed the gripper: never the truth, within a person's
  // errors (centimetres at most).
  const double grasp_error = s["perception_error_grasp_m"].get<double>();
  EXPECT_GT(grasp_error, 1e-4) << "the model is not told the true position";
  EXPECT_LT(grasp_error, 0.03);
  EXPECT_GT(s["perception_error_release_m"].get<double>(), 1e-4);
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  EXPECT_LE(read_log(dir).max_net_to_operator_J, s["energy"]["initial_tanks_J"].get<double>());
  fs::remove_all(dir);
}

// A batch resumes where it stopped, keeps its finished rows, and refuses to mix in other options.
TEST(CliTeleop, ATrialBatchResumesAndRefusesOtherOptions) {
  const fs::path dir = out_dir("batch");
  const std::string batch =
      "teleop --sim --lockstep --operator oracle --trials 1 --seed 4 --max-duration 1.5 --no-plots --out " +
      dir.string();
  RunResult r = run_vfix(batch);
  EXPECT_EQ(r.status, 2) << "a 1.5 s trial cannot finish the task: " << r.out;
  EXPECT_NE(r.out.find("paired over 1 seeds"), std::string::npos) << r.out;
  std::ifstream first(dir / "trials.csv");
  std::stringstream table_stream;
  table_stream << first.rdbuf();
  const std::string table = table_stream.str();
  const std::string header = table.substr(0, table.find('\n'));
  EXPECT_EQ(header.rfind("seed,fixtures,success,target_bolt,grasp_time_s,place_time_s", 0), 0u) << header;
  for (const char* column : {",grasp_attempts,", ",place_attempts,", ",parts_disturbed,", ",contacts_other_parts,",
                             ",closest_other_part_m,", ",max_net_energy_J,", ",perception_error_release_m"})
    EXPECT_NE(header.find(column), std::string::npos) << column;
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 3) << "header and two trials";

  r = run_vfix(batch);
  EXPECT_EQ(r.status, 2);
  std::size_t skipped = 0;
  for (std::size_t at = r.out.find("finished before"); at != std::string::npos;
       at = r.out.find("finished before", at + 1))
    ++skipped;
  EXPECT_EQ(skipped, 2u) << "both trials of the seed were skipped: " << r.out;
  std::ifstream again(dir / "trials.csv");
  std::stringstream table_again;
  table_again << again.rdbuf();
  EXPECT_EQ(table_again.str(), table) << "nothing rerun, nothing lost";

  r = run_vfix("teleop --sim --lockstep --operator human --trials 1 --seed 4 --max-duration 1.5 --no-plots --out " +
               dir.string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("batch.txt: this folder holds a batch run with other options"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

std::string row_of(const fs::path& batch_dir, const std::string& seed_and_fixtures) {
  std::ifstream in(batch_dir / "trials.csv");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(seed_and_fixtures + ",", 0) == 0) return line;
  return "";
}

// A second guidance design reuses a batch's trials without fixtures: without fixtures the task
// plays no part (a trial run with the other task gives the same row), so only the trials with
// fixtures run; a batch of other options is refused.
TEST(CliTeleop, ABatchOfAnotherTaskTakesTheTrialsWithoutFixturesFromAnEarlierOne) {
  const fs::path first = out_dir("design_a"), second = out_dir("design_b"), rerun = out_dir("design_b_all");
  const std::string options = "teleop --sim --lockstep --operator oracle --trials 1 --seed 4 --no-plots";
  const std::string limit = " --max-duration 1.5";
  const std::string strong = " --task " + (fs::path(VFIX_DATA_DIR) / "tasks" / "pick_and_place_strong.yaml").string();
  ASSERT_NE(run_vfix(options + limit + " --out " + first.string()).status, 1);
  ASSERT_NE(run_vfix(options + limit + strong + " --out " + rerun.string()).status, 1);
  const std::string without = row_of(first, "4,0");
  ASSERT_FALSE(without.empty());
  EXPECT_EQ(row_of(rerun, "4,0"), without) << "the task changes nothing without fixtures";
  EXPECT_NE(row_of(rerun, "4,1"), row_of(first, "4,1")) << "but it does with them";

  RunResult r = run_vfix(options + limit + strong + " --without-from " + first.string() + " --out " + second.string());
  ASSERT_NE(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("without fixtures: 1 trials taken from"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(second / "seed4_novf")) << "not run again";
  EXPECT_TRUE(fs::exists(second / "seed4_vf" / "summary.json"));
  EXPECT_EQ(row_of(second, "4,0"), without);
  EXPECT_EQ(row_of(second, "4,1"), row_of(rerun, "4,1"));
  EXPECT_NE(r.out.find("paired over 1 seeds"), std::string::npos) << r.out;

  // The two designs against each other, from what ran: nothing runs again.
  r = run_vfix(options + limit + strong + " --without-from " + first.string() + " --report-only --against " +
               first.string() + " --out " + second.string());
  ASSERT_NE(r.status, 1) << r.out;
  EXPECT_EQ(r.out.find("finished before"), std::string::npos) << "report only: " << r.out;
  EXPECT_NE(r.out.find("paired over 1 seeds (with fixtures: " + second.string() + " - " + first.string()),
            std::string::npos)
      << r.out;
  EXPECT_EQ(run_vfix(options + " --report-only --out " + out_dir("design_none").string()).status, 1);

  r = run_vfix(options + " --max-duration 1.2" + strong + " --without-from " + first.string() + " --out " +
               out_dir("design_c").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("that batch ran with other options than this one (only the task may differ)"), std::string::npos)
      << r.out;
  for (const fs::path& d : {first, second, rerun, out_dir("design_c")}) fs::remove_all(d);
}

// A delay curve: a trial folder per delay, loss and seed, a row per point in curve.csv; run again,
// it reads its trials back instead of running them, and it refuses a folder of other options.
TEST(CliTeleop, ADelayCurveWritesARowPerPointAndResumes) {
  const fs::path dir = out_dir("curve");
  const std::string sweep =
      "teleop --sim --lockstep --operator oracle --delay-curve 0,50 --losses 0.1 --trials 1 --seed 4 "
      "--max-duration 1.5 --out " +
      dir.string();
  RunResult r = run_vfix(sweep);
  ASSERT_EQ(r.status, 0) << "every trial passive: " << r.out;
  EXPECT_TRUE(fs::exists(dir / "d50ms_loss0.1" / "seed4" / "summary.json"));
  EXPECT_TRUE(fs::exists(dir / "curve.png"));
  std::ifstream in(dir / "curve.csv");
  std::stringstream csv_stream;
  csv_stream << in.rdbuf();
  const std::string csv = csv_stream.str();
  std::stringstream lines(csv);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line.rfind("delay_ms,loss,trials,successes,success_rate,place_time_median_s,tank_master_min_J", 0), 0u)
      << line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(lines, line)) {
    std::stringstream ss(line);
    std::string cell;
    rows.emplace_back();
    while (std::getline(ss, cell, ',')) rows.back().push_back(cell);
  }
  ASSERT_EQ(rows.size(), 2u) << csv;
  EXPECT_EQ(rows[0][0], "0");
  EXPECT_EQ(rows[1][0], "50");
  for (const auto& row : rows) {
    EXPECT_EQ(row[1], "0.1");
    EXPECT_EQ(row[2], "1") << "one seed per point";
    EXPECT_EQ(row[3], "0") << "a 1.5 s trial cannot finish the task";
    EXPECT_EQ(row[11], "1") << "passive";
  }

  r = run_vfix(sweep);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out.find("curve trial"), std::string::npos) << "nothing run again: " << r.out;
  std::ifstream again(dir / "curve.csv");
  std::stringstream csv_again;
  csv_again << again.rdbuf();
  EXPECT_EQ(csv_again.str(), csv);

  // Report only: a point without finished trials is left out, nothing runs.
  r = run_vfix(
      "teleop --sim --lockstep --operator oracle --delay-curve 0,50,100 --losses 0.1 --trials 2 --seed 4 "
      "--max-duration 1.5 --report-only --out " +
      dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(r.out.find("curve trial"), std::string::npos) << r.out;
  std::ifstream reported(dir / "curve.csv");
  std::stringstream reported_csv;
  reported_csv << reported.rdbuf();
  EXPECT_EQ(reported_csv.str(), csv) << "seed 5 and 100 ms have not run";
  r = run_vfix("teleop --sim --lockstep --operator oracle --delay-curve 0 --trials 1 --report-only --out " +
               out_dir("curve_none").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("curve.txt: missing"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(out_dir("curve_none"))) << "nothing written";

  r = run_vfix(
      "teleop --sim --lockstep --operator oracle --delay-curve 0 --losses 0.1 --trials 1 --seed 4 "
      "--max-duration 1.5 --transfer threshold --out " +
      dir.string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("curve.txt: this folder holds a sweep run with other options"), std::string::npos) << r.out;
  r = run_vfix("teleop --sim --lockstep --delay-curve 0,50 --out " + dir.string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--delay-curve needs --trials"), std::string::npos) << r.out;
  fs::remove_all(dir);
}

// vfix teleop --sim --master force-dimension on the fake libdhd (its handle held still), headless,
// its forces recorded in `force_file`: the child's pid.
pid_t start_real_master_session(const fs::path& out, const std::string& force_file, const char* max_duration_s) {
  const pid_t child = fork();
  if (child == 0) {
    setenv("VFIX_FAKE_DHD_FORCE_FILE", force_file.c_str(), 1);
    unsetenv("DISPLAY");
    unsetenv("WAYLAND_DISPLAY");
    const std::string o = out.string();
    execl(VFIX_BINARY, VFIX_BINARY, "teleop", "--sim", "--master", "force-dimension", "--library", VFIX_FAKE_DHD,
          "--max-duration", max_duration_s, "--camera-hz", "5", "--no-plots", "--out", o.c_str(), nullptr);
    _exit(127);
  }
  return child;
}

// The fake libdhd's record: the last force x y z, the largest magnitude so far, forces enabled.
struct ForceRecord {
  double last[3] = {1, 1, 1}, largest_N = 0, enabled = 1;
};
ForceRecord read_force_record(const std::string& force_file) {
  double v[5] = {1, 1, 1, 0, 1};
  std::ifstream(force_file, std::ios::binary).read(reinterpret_cast<char*>(v), sizeof v);
  return {{v[0], v[1], v[2]}, v[3], v[4]};
}

// An Omega 7 (here the fake libdhd, its handle held still) on the simulated world, in real time:
// the person at it is the operator. The gripper's weight reaches the device and nothing above the
// Omega 7's 12 N; the session ends at zero force with forces disabled; headless, the camera view
// with the fixtures drawn over it is written to view.mp4 at the camera rate, one frame per period
// of the session's time (a frame processed late is repeated).
TEST(CliTeleop, ARealMasterOnTheSimulatedWorldFeelsTheLoadAndGetsTheCameraView) {
  const fs::path out = out_dir("omega");
  const std::string force_file =
      (fs::temp_directory_path() / ("vfix_omega_force_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  const pid_t child = start_real_master_session(out, force_file, "6");
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const ForceRecord force = read_force_record(force_file);
  EXPECT_GT(force.largest_N, 5.0) << "the master did feel the gripper's weight";
  EXPECT_LE(force.largest_N, 12.0 + 1e-9);
  EXPECT_EQ(force.last[0] * force.last[0] + force.last[1] * force.last[1] + force.last[2] * force.last[2], 0.0);
  EXPECT_EQ(force.enabled, 0.0) << "forces disabled";

  const nlohmann::json s = summary(out);
  EXPECT_EQ(s["operator"], "person");
  EXPECT_EQ(s["master"], "force-dimension");
  EXPECT_FALSE(s["lockstep"].get<bool>());
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  // Measured time: the 6 s of the loop's cycles, and a little more where the machine made it late.
  EXPECT_GE(s["duration_s"].get<double>(), 5.99);
  EXPECT_LT(s["duration_s"].get<double>(), 7.5);
  const LogFigures log = read_log(out);
  EXPECT_GT(log.rows, 5900u) << "1 kHz for 6 s";
  EXPECT_TRUE(log.finite);

  cv::VideoCapture video((out / "view.mp4").string());
  ASSERT_TRUE(video.isOpened());
  const cv::Mat start = cv::imread((out / "camera_start.png").string());
  ASSERT_FALSE(start.empty());
  const auto green = [](const cv::Mat& bgr) {  // the attracting fixtures' rings
    cv::Mat mask;
    cv::inRange(bgr, cv::Scalar(0, 170, 0), cv::Scalar(120, 255, 120), mask);
    return cv::countNonZero(mask);
  };
  int frames = 0, most_green_added = 0;
  for (cv::Mat frame; video.read(frame); ++frames) {
    ASSERT_EQ(frame.size(), start.size());
    most_green_added = std::max(most_green_added, green(frame) - green(start));
  }
  const int processed = s["perception"]["frames"].get<int>();
  EXPECT_GE(processed, 2);
  // From the first processed frame to the session's end at 5 frames per second.
  EXPECT_GE(frames, processed);
  EXPECT_LE(frames, 31);
  EXPECT_GT(most_green_added, 100) << "the bolts, which attract while the gripper is empty, are ringed";
  fs::remove_all(out);
  std::remove(force_file.c_str());
}

// Ctrl-C in a session with a real master: the loop stops, the outputs are written as at the end,
// and the device is left at zero force with forces disabled.
TEST(CliTeleop, CtrlCEndsARealMasterSessionWithItsOutputsAtZeroForce) {
  const fs::path out = out_dir("omega_int");
  const std::string force_file =
      (fs::temp_directory_path() / ("vfix_omega_int_" + std::to_string(::getpid()))).string();
  fs::remove_all(out);
  const pid_t child = start_real_master_session(out, force_file, "60");
  bool running = false;
  for (int i = 0; i < 200 && !running; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    running = fs::exists(out / "log.csv");
  }
  ASSERT_TRUE(running) << "the session did not start";
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));
  kill(child, SIGINT);
  int status = 0;
  waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status)) << "ended by its own hand, not killed";
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const ForceRecord force = read_force_record(force_file);
  EXPECT_GT(force.largest_N, 5.0);
  EXPECT_EQ(force.last[0] * force.last[0] + force.last[1] * force.last[1] + force.last[2] * force.last[2], 0.0);
  EXPECT_EQ(force.enabled, 0.0) << "forces disabled";
  const nlohmann::json s = summary(out);
  EXPECT_GT(s["duration_s"].get<double>(), 1.0);
  EXPECT_LT(s["duration_s"].get<double>(), 30.0) << "stopped, not run to --max-duration";
  EXPECT_TRUE(fs::exists(out / "view.mp4"));
  fs::remove_all(out);
  std::remove(force_file.c_str());
}

// The depth-error x trust sweep, from trials that have finished: a cell's figures over the seeds
// asked for, failed trials counted at the time limit. The cell's table is the held-out batch's
// (seeds 1001-1004: with fixtures 3 of 4 placed, at 17.865, 17.711 and 14.649 s; without, 2 of 4,
// at 18.001 and 14.649 s); a cell with no trials yet counts none.
TEST(CliTeleop, AnOperatorSweepReportsEachCellFromItsTrials) {
  const fs::path out = out_dir("sweep");
  fs::remove_all(out);
  fs::create_directories(out / "bias6mm_trust0.7");
  fs::copy_file(fs::path(VFIX_DATA_DIR) / "trials/held_out/trials.csv", out / "bias6mm_trust0.7/trials.csv");
  const RunResult r = run_vfix(
      "teleop --sim --trials 4 --seed 1001 --sweep-depth-bias-mm 6 --sweep-trust 0.7,1 "
      "--report-only --out " +
      out.string());
  EXPECT_EQ(r.status, 0) << r.out;
  std::ifstream in(out / "sweep.csv");
  std::string header, first, second;
  std::getline(in, header);
  std::getline(in, first);
  std::getline(in, second);
  EXPECT_EQ(header.rfind("depth_bias_mm,trust,seeds,success_with,success_without,place_time_median_with_s,", 0), 0u);
  std::vector<double> v;
  std::stringstream ss(first);
  for (std::string cell; std::getline(ss, cell, ',');) v.push_back(std::stod(cell));
  ASSERT_EQ(v.size(), 15u) << first;
  EXPECT_EQ(v[0], 6);
  EXPECT_DOUBLE_EQ(v[1], 0.7);
  EXPECT_EQ(v[2], 4) << "seeds";
  EXPECT_EQ(v[3], 3) << "placed with fixtures";
  EXPECT_EQ(v[4], 2) << "placed without";
  EXPECT_NEAR(v[5], 0.5 * (17.711 + 17.865), 1e-6);
  EXPECT_NEAR(v[6], 0.5 * (18.001 + 40.0), 1e-6) << "two failures at the 40 s limit";
  EXPECT_EQ(v[13], 8) << "passive trials";
  EXPECT_EQ(second.rfind("6,1,0,0,0,", 0), 0u) << "no trials in the second cell yet: " << second;
  fs::remove_all(out);
}

// A batch of an earlier revision of the human operator model is never resumed with this one (its
// rows would mix two models), but its rows can still be reported, with a note of their revision.
TEST(CliTeleop, ABatchOfAnEarlierHumanModelIsReportedButNotResumed) {
  const fs::path out = out_dir("earlier_model");
  fs::remove_all(out);
  fs::create_directories(out);
  for (const char* f : {"batch.txt", "trials.csv"})
    fs::copy_file(fs::path(VFIX_DATA_DIR) / "trials/held_out" / f, out / f);
  const std::string options = "teleop --sim --lockstep --trials 40 --seed 1001 --low-tank-damping 100 --no-plots";
  RunResult r = run_vfix(options + " --out " + out.string());
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("human_model_revision: "), std::string::npos) << "the difference is shown: " << r.out;
  r = run_vfix(options + " --report-only --out " + out.string());
  EXPECT_NE(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("ran with the human operator model's revision 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("with fixtures: success 32/40; without: 13/40"), std::string::npos) << r.out;
  // A second design's batch of that revision, reported with its trials without fixtures from the first.
  const fs::path strong = out_dir("earlier_model_strong");
  fs::remove_all(strong);
  fs::create_directories(strong);
  fs::copy_file(fs::path(VFIX_DATA_DIR) / "trials/held_out_strong/trials.csv", strong / "trials.csv");
  {
    // Its batch.txt names the first batch's folder where it was run: here, the copy above.
    std::ifstream in(fs::path(VFIX_DATA_DIR) / "trials/held_out_strong/batch.txt");
    std::stringstream recorded;
    recorded << in.rdbuf();
    std::string batch = recorded.str();
    const std::string key = "without_from: ";
    const auto at = batch.find(key);
    ASSERT_NE(at, std::string::npos) << batch;
    batch.replace(at + key.size(), batch.find('\n', at) - at - key.size(), out.string());
    std::ofstream(strong / "batch.txt") << batch;
  }
  const std::string second = options + " --task " +
                             (fs::path(VFIX_DATA_DIR) / "tasks" / "pick_and_place_strong.yaml").string() +
                             " --without-from " + out.string();
  r = run_vfix(second + " --report-only --out " + strong.string());
  EXPECT_NE(r.status, 1) << r.out;
  EXPECT_NE(r.out.find("with fixtures: success 35/40; without: 13/40"), std::string::npos) << r.out;
  EXPECT_EQ(run_vfix(second + " --out " + strong.string()).status, 1) << "but not resumed";
  fs::remove_all(strong);
  fs::remove_all(out);
}

TEST(CliTeleop, BadInputIsNamed) {
  const std::string bad = write_temp_file("bad_operator.csv", "t,x,y,z,gripper\n0,0,0,0,0\n0.5,0,0,oops,0\n");
  RunResult r = run_vfix("teleop --sim --lockstep --operator-trajectory " + bad + " --out " + out_dir("bad").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("bad_operator.csv:3: expected five numbers"), std::string::npos) << r.out;
  r = run_vfix("teleop --lockstep --out " + out_dir("bad").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("choose --sim"), std::string::npos) << r.out;
  r = run_vfix("teleop --sim --scheme push-pull --out " + out_dir("bad").string());
  EXPECT_NE(r.status, 0);
  r = run_vfix("teleop --sim --operator telepath --out " + out_dir("bad").string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("telepath"), std::string::npos) << r.out;
  r = run_vfix("teleop --sim --trust 1.5 --out " + out_dir("bad").string());
  EXPECT_NE(r.status, 0);
  r = run_vfix("teleop --sim --master force-dimension --lockstep --out " + out_dir("bad").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("not --lockstep"), std::string::npos) << r.out;
  r = run_vfix("teleop --sim --master force-dimension --library /nonexistent/libdhd.so --out " +
               out_dir("bad").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("/nonexistent/libdhd.so"), std::string::npos) << r.out;
  fs::remove_all(out_dir("bad"));
}

}  // namespace
}  // namespace vfix::test
