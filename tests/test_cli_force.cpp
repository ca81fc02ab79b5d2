// `vfix force` end to end: output format, agreement with the library, and its errors.
#include <gtest/gtest.h>

#include <algorithm>

#include <sstream>
#include <string>

#include "cli_runner.hpp"
#include "test_files.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/parts_csv.hpp"
#include "vfix/constraints/task_config.hpp"

namespace {

using namespace vfix;

using test::RunResult;
RunResult run(const std::string& args) { return test::run_vfix(args); }

std::string write_file(const std::string& name, const std::string& text) {
  return vfix::test::write_temp_file(name, text);
}

const std::string kParts = std::string(VFIX_DATA_DIR) + "/demo/parts.csv";

TEST(CliForce, PrintsTheLibrarysForceAsThreeNumbers) {
  const RunResult r = run("force --parts " + kParts + " --at 0.52,0.03,0.07");
  ASSERT_EQ(r.status, 0) << r.out;
  std::istringstream in(r.out);
  double fx, fy, fz;
  ASSERT_TRUE(in >> fx >> fy >> fz) << r.out;
  std::string rest;
  EXPECT_FALSE(in >> rest) << "more than three numbers: " << r.out;

  using namespace vfix::constraints;
  FixtureSetBuilder builder(TaskConfig::defaults());
  const auto set = builder.build(read_last_parts(kParts));
  const Eigen::Vector3d f = set->force({0.52, 0.03, 0.07}, TaskState::free());
  EXPECT_NEAR(fx, f.x(), 1e-6);
  EXPECT_NEAR(fy, f.y(), 1e-6);
  EXPECT_NEAR(fz, f.z(), 1e-6);
  EXPECT_GT(f.norm(), 0.1) << "the demo point should feel a bolt";
}

TEST(CliForce, HoldingChangesTheSignNearAnotherBolt) {
  // Next to bolt 2, holding bolt 1: bolt 2 now pushes away instead of pulling in.
  using namespace vfix::constraints;
  const PartSet parts = read_last_parts(kParts);
  const Part* b2 = nullptr;
  for (const auto& p : parts.parts)
    if (p.track_id == 2) b2 = &p;
  ASSERT_NE(b2, nullptr);
  const Eigen::Vector3d at = b2->p_base + Eigen::Vector3d(0.01, 0.0, 0.0);
  std::ostringstream where;
  where.precision(9);
  where << at.x() << "," << at.y() << "," << at.z();
  const RunResult free_run = run("force --parts " + kParts + " --at " + where.str());
  const RunResult held_run = run("force --parts " + kParts + " --at " + where.str() + " --holding 1");
  ASSERT_EQ(free_run.status, 0) << free_run.out;
  ASSERT_EQ(held_run.status, 0) << held_run.out;
  double f_free, f_held;
  std::istringstream(free_run.out) >> f_free;
  std::istringstream(held_run.out) >> f_held;
  EXPECT_LT(f_free, -0.1) << "free: pulled back towards bolt 2 (-x)";
  EXPECT_GT(f_held, 0.1) << "holding 1: pushed away from bolt 2 (+x)";
}

TEST(CliForce, HelpDocumentsTheParametersInForce) {
  const RunResult r = run("force --help");
  EXPECT_EQ(r.status, 0);
  for (const char* word : {"lambda", "core radius", "saturation", "N/m", "--holding", "--task"}) {
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " missing from:\n" << r.out;
  }
}

TEST(CliForce, ErrorsNameTheProblem) {
  RunResult r = run("force --parts " + kParts + " --at 1,2");
  EXPECT_NE(r.status, 0);
  r = run("force --parts " + kParts + " --at 0.5,0,0.1 --holding 99");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("--holding 99"), std::string::npos) << r.out;
  r = run("force --parts " + kParts + " --at nan,0,0.1");
  EXPECT_NE(r.status, 0) << r.out;
  const std::string bad = write_file("unknown_class.csv", "stamp,track_id,class,x,y,z\n0,1,nut,0.5,0,0.05\n");
  r = run("force --parts " + bad + " --at 0.5,0,0.1");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("class 'nut'"), std::string::npos) << r.out;
  const std::string task = write_file("neg_gain.yaml", "fixtures:\n  profile:\n    gain_N: -1\n");
  r = run("force --parts " + kParts + " --task " + task + " --at 0.5,0,0.1");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("gain_N"), std::string::npos) << r.out;
}

TEST(CliForce, MapShowsBothPhases) {
  const RunResult r = run("force --parts " + kParts + " --map");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto free_at = r.out.find("Phase FREE"), holding_at = r.out.find("Phase HOLDING");
  ASSERT_NE(free_at, std::string::npos);
  ASSERT_NE(holding_at, std::string::npos);
  // Each map reports its peak force: felt, and within the saturation (10 N by default).
  for (const auto start : {free_at, holding_at}) {
    const auto peak_at = r.out.find("peak |F| on this map: ", start);
    ASSERT_NE(peak_at, std::string::npos);
    const double peak = std::stod(r.out.substr(peak_at + 22));
    EXPECT_GT(peak, 0.5);
    EXPECT_LE(peak, 10.0 + 1e-9);
  }
  // The demo's four parts are marked in the FREE map's cells: three bolts and the fixture.
  int bolts = 0, fixtures = 0;
  std::istringstream rows(r.out.substr(free_at, holding_at - free_at));
  for (std::string row; std::getline(rows, row);) {
    if (row.rfind("  ", 0) != 0 || row.find("peak") != std::string::npos) continue;  // map rows only
    bolts += static_cast<int>(std::count(row.begin(), row.end(), 'B'));
    fixtures += static_cast<int>(std::count(row.begin(), row.end(), 'F'));
  }
  EXPECT_EQ(bolts, 3);
  EXPECT_EQ(fixtures, 1);
}

}  // namespace
