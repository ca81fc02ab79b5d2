// The long run: the live session's dry run (data/live/dry_run.yaml, every peer in-process) in real
// time for VFIX_SOAK_MINUTES (default 2; ./scripts/soak.sh 30 for the half-hour run of
// docs/hardware.md). It checks and prints what a long run must show: resident memory flat, no log
// row dropped and every row in log.csv, overruns counted, the loop body's p99 and p99.9 and the
// wake-up lateness over the whole run.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_runner.hpp"

namespace vfix::test {
namespace {

namespace fs = std::filesystem;

TEST(LiveSoak, RealTimeDryRunKeepsMemoryFlatAndEveryLogRow) {
  const char* env = std::getenv("VFIX_SOAK_MINUTES");
  const double minutes = env ? std::atof(env) : 2.0;
  ASSERT_GT(minutes, 0.2) << "VFIX_SOAK_MINUTES: a run of at least 12 s";
  const fs::path out = fs::temp_directory_path() / ("vfix_soak_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const std::string duration = std::to_string(minutes * 60);
  const RunResult r =
      run_vfix("teleop --config " VFIX_DATA_DIR "/live/dry_run.yaml --duration " + duration + " --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out / "summary.json");
  const nlohmann::json s = nlohmann::json::parse(in);
  EXPECT_EQ(s["stop"], "duration reached");

  std::ifstream log(out / "log.csv");
  std::size_t rows = 0;
  for (std::string line; std::getline(log, line);) ++rows;
  const long written = s["log"]["rows_written"].get<long>(), dropped = s["log"]["rows_dropped"].get<long>();
  EXPECT_EQ(dropped, 0);
  EXPECT_EQ(static_cast<long>(rows) - 1, written) << "every row written is in log.csv";
  const nlohmann::json& loop = s["loop"];
  const long cycles = loop["cycles"].get<long>(), overruns = loop["overruns"].get<long>();
  // One row per cycle but the first; the periods skipped after an overrun have none.
  EXPECT_EQ(written, cycles - 1);
  EXPECT_NEAR(static_cast<double>(cycles + overruns), minutes * 60e3, minutes * 60e3 * 0.002 + 5);

  const nlohmann::json& m = s["memory"];
  const double settled = m["rss_MB_at_10s"].get<double>(), end = m["rss_MB_end"].get<double>();
  const double growth = m["rss_growth_MB_per_min"].get<double>();
  EXPECT_GE(m["samples"].get<int>(), static_cast<int>(minutes * 60) - 2) << "one sample a second";
  EXPECT_LT(end - settled, 8.0) << "resident memory flat after the first 10 s";
  // Resident memory goes up and down by a few megabytes as image buffers are mapped and unmapped:
  // a slope over a few minutes is mostly that noise, so the rate is judged on long runs only.
  if (minutes >= 20) {
    EXPECT_LT(std::abs(growth), 0.5) << "MB/min";
  }
  EXPECT_EQ(s["nonfinite_commands"].get<long>(), 0);
  EXPECT_TRUE(s["energy"]["passive"].get<bool>());

  std::printf(
      "FIGURES soak %.1f min: %ld cycles, %ld overruns, %ld rows written, %ld dropped; resident memory %.1f MB at 10 "
      "s, "
      "%.1f MB at the end, %.1f MB max, growth %.3f MB/min; body p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f "
      "us; lateness p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us; real-time %s; perception frames %ld\n",
      minutes, cycles, overruns, written, dropped, settled, end, m["rss_MB_max"].get<double>(), growth,
      1e6 * loop["body_p50_s"].get<double>(), 1e6 * loop["body_p99_s"].get<double>(),
      1e6 * loop["body_p999_s"].get<double>(), 1e6 * loop["body_max_s"].get<double>(),
      1e6 * loop["lateness_p50_s"].get<double>(), 1e6 * loop["lateness_p99_s"].get<double>(),
      1e6 * loop["lateness_p999_s"].get<double>(), 1e6 * loop["lateness_max_s"].get<double>(),
      loop["realtime_granted"].get<bool>() ? "granted" : "refused", s["perception_frames"].get<long>());
  fs::remove_all(out);
}

}  // namespace
}  // namespace vfix::test
