// The perception thread's pipeline on a bundled rendered dataset: parts become fixtures, and with
// the occupancy fixture the scene octree grows over the frames and repels the tool from occupied
// space that is no known part.
#include <gtest/gtest.h>

#include <octomap/OcTree.h>
#include <unistd.h>
#include <map>
#include <sstream>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "vfix/constraints/occupancy.hpp"
#include "vfix/constraints/task_config.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/pipeline/fixture_pipeline.hpp"

namespace vfix::pipeline {
namespace {

namespace fs = std::filesystem;

struct PipelineRun {
  std::shared_ptr<const constraints::FixtureSet> last;
  std::vector<Eigen::Vector3d> occupied;                     // voxel centres at the end
  std::map<std::uint64_t, std::size_t> fixtures_by_version;  // what each process() published
  std::string csv_header;
  std::map<std::uint64_t, std::vector<std::vector<std::string>>> csv_rows_by_version;
};

PipelineRun run_dataset(const std::string& task_file) {
  const perception::Dataset data = perception::load_dataset(VFIX_DATA_DIR "/datasets/table_a");
  const constraints::TaskConfig task = constraints::load_task_config(task_file);
  const perception::DetectorConfig detector = perception::load_detector_config(task_file);
  core::SnapshotChannel<constraints::FixtureSet> channel;
  auto reader = channel.subscribe();
  const std::string csv =
      (fs::temp_directory_path() / ("vfix_pipeline_" + std::to_string(::getpid()) + ".csv")).string();
  PipelineRun run;
  {
    FixturePipeline pipeline(data.calibration, detector, task, channel, csv);
    for (const perception::DatasetFrame& f : data.frames) {
      run.last = pipeline.process(f.stamp_s, cv::imread(f.left_path, cv::IMREAD_COLOR),
                                  cv::imread(f.right_path, cv::IMREAD_COLOR), *f.T_base_camera);
      EXPECT_EQ(reader->latest(), run.last.get()) << "published";
      run.fixtures_by_version[run.last->version()] = run.last->fixtures().size();
    }
    if (pipeline.scene_octree()) run.occupied = constraints::occupied_voxel_centres(*pipeline.scene_octree());
  }
  std::ifstream in(csv);
  std::string line;
  std::getline(in, run.csv_header);
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    run.csv_rows_by_version[std::stoull(cells.at(1))].push_back(cells);
  }
  fs::remove(csv);
  return run;
}

TEST(FixturePipeline, TurnsTheBundledDatasetsPartsIntoFixtures) {
  const PipelineRun run = run_dataset(VFIX_DATA_DIR "/tasks/pick_and_place.yaml");  // occupancy disabled
  ASSERT_TRUE(run.last);
  int bolts = 0, fixtures = 0;
  for (const constraints::Fixture& f : run.last->fixtures()) (f.class_name == "bolt" ? bolts : fixtures) += 1;
  EXPECT_EQ(bolts, 4);
  EXPECT_EQ(fixtures, 1);
  EXPECT_FALSE(run.last->has_occupancy());
  // fixtures.csv: one row per fixture of every published set, the last set's rows where its fixtures are.
  EXPECT_EQ(run.csv_header, "stamp,version,track_id,class,x,y,z,role_free,role_holding");
  for (const auto& [version, count] : run.fixtures_by_version) {
    const auto rows = run.csv_rows_by_version.find(version);
    const std::size_t written = rows == run.csv_rows_by_version.end() ? 0 : rows->second.size();
    EXPECT_EQ(written, count) << "version " << version;
  }
  const auto& last_rows = run.csv_rows_by_version.at(run.last->version());
  ASSERT_EQ(last_rows.size(), run.last->fixtures().size());
  for (std::size_t i = 0; i < last_rows.size(); ++i) {
    const constraints::Fixture& f = run.last->fixtures()[i];
    ASSERT_EQ(last_rows[i].size(), 9u);
    EXPECT_EQ(std::stoi(last_rows[i][2]), f.track_id);
    EXPECT_EQ(last_rows[i][3], f.class_name);
    const Eigen::Vector3d p(std::stod(last_rows[i][4]), std::stod(last_rows[i][5]), std::stod(last_rows[i][6]));
    EXPECT_LT((p - f.p_base).norm(), 1e-6) << "row " << i;
  }
}

TEST(FixturePipeline, TheSceneOctreeRepelsFromOccupiedSpaceThatIsNoPart) {
  const PipelineRun run = run_dataset(VFIX_DATA_DIR "/tasks/default.yaml");  // occupancy enabled
  ASSERT_TRUE(run.last);
  ASSERT_TRUE(run.last->has_occupancy());
  ASSERT_GT(run.occupied.size(), 200u);
  // Occupied voxels away from every part (the distractors): just above them the tool is pushed up.
  int away = 0, pushed_up = 0;
  for (const Eigen::Vector3d& v : run.occupied) {
    bool near_part = false;
    for (const constraints::Fixture& f : run.last->fixtures()) near_part |= (v - f.p_base).head<2>().norm() < 0.06;
    if (near_part) continue;
    ++away;
    const Eigen::Vector3d F = run.last->force(v + Eigen::Vector3d(0, 0, 0.02), constraints::TaskState::free());
    pushed_up += F.z() > 0.0 ? 1 : 0;
  }
  ASSERT_GT(away, 20) << "the scene has distractors";
  EXPECT_GT(pushed_up, away * 8 / 10) << pushed_up << " of " << away;
}

TEST(FixturePipeline, AFixturesFileThatCannotBeWrittenIsAnErrorNamingIt) {
  const perception::Dataset data = perception::load_dataset(VFIX_DATA_DIR "/datasets/table_a");
  core::SnapshotChannel<constraints::FixtureSet> channel;
  try {
    FixturePipeline pipeline(data.calibration, perception::DetectorConfig{}, constraints::TaskConfig::defaults(),
                             channel, "/dev/full");  // accepts the open, fails every write
    FAIL() << "a fixtures.csv that cannot be written was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vfix::pipeline
