// The simulated teleoperation session end to end: vfix teleop --sim --lockstep, its logs and
// summary; passivity recomputed here from the logged forces and positions.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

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

// The paper's outcome: attraction to all bolts at start, roles switched at grasp, the bolt in the
// hole, guidance small next to the wrist force, tanks above H_min, passive by the log.
TEST(CliTeleop, PickAndPlaceWithFixturesSucceedsAsInThePaper) {
  const fs::path dir = out_dir("paper");
  const RunResult r = run_vfix("teleop --sim --lockstep --seed 2 --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("success: yes"), std::string::npos) << r.out;
  const nlohmann::json s = summary(dir);
  EXPECT_TRUE(s["success"].get<bool>());
  EXPECT_TRUE(s["roles_free_ok"].get<bool>()) << "all bolts attract at start";
  EXPECT_TRUE(s["roles_holding_ok"].get<bool>()) << "at grasp the others repel and the fixture attracts";
  EXPECT_GT(s["holding_phase_at_s"].get<double>(), 0.0);
  EXPECT_NEAR(s["holding_phase_at_s"].get<double>(), s["grasp_time_s"].get<double>(), 0.5) << "vfix saw the grasp";
  EXPECT_LE(s["vf_to_ext_ratio"].get<double>(), 0.10);
  EXPECT_GT(s["max_F_vf_holding_N"].get<double>(), 0.05) << "guidance was felt while holding";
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
// Guaranteed under delay and loss: passivity from the log (the net energy delivered to the operator
// never exceeds both tanks' initial budget), finite forces within the device limit, and a channel
// that only loses energy. Not guaranteed: the tanks' lower bound. Under delay the tanks may end a
// cycle below H_min by the margins asserted here (see the comment below); docs/teleop.md says so.
TEST(CliTeleop, PassiveUnderDelayAndLossWhileTanksMayDipBelowHMinByStatedMargins) {
  const fs::path dir = out_dir("delay");
  const RunResult r = run_vfix(
      "teleop --sim --lockstep --seed 2 --delay-ms 100 --loss 0.1 --camera-hz 10 --no-plots --out " + dir.string());
  ASSERT_EQ(r.status, 0) << r.out;
  const nlohmann::json s = summary(dir);
  const LogFigures log = read_log(dir);
  EXPECT_TRUE(log.finite);
  EXPECT_LE(log.largest_force_N, 12.0 + 1e-6);
  EXPECT_LE(log.max_net_to_operator_J, s["energy"]["initial_tanks_J"].get<double>());
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());
  EXPECT_LE(s["energy"]["channel_received_J"].get<double>(), s["energy"]["channel_sent_J"].get<double>() + 1e-9)
      << "delay and loss can only lose energy";
  // The advance payment bounds the next cycle's work from the last displacement, which a handle
  // bouncing off its workspace wall can outgrow (measured: up to 0.2 mJ short); the slave tank
  // books the arm's own damper, which a zero-order hold cannot bound exactly (up to 15 mJ short).
  EXPECT_GE(s["tank_master_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 1e-3);
  EXPECT_GE(s["tank_slave_min_J"].get<double>(), s["tank_H_min_J"].get<double>() - 0.03);
  fs::remove_all(dir);
}

TEST(CliTeleop, WithoutFixturesAndPositionPositionTheTaskIsStillDone) {
  const fs::path dir = out_dir("pp");
  const RunResult r = run_vfix(
      "teleop --sim --lockstep --seed 3 --no-fixtures --scheme position-position --no-plots --out " + dir.string());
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
  fs::remove_all(out_dir("bad"));
}

}  // namespace
}  // namespace vfix::test
