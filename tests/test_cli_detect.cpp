// `vfix detect` end to end on the bundled datasets: the accuracy the perception issue asks for.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <octomap/OcTree.h>

#include "cli_runner.hpp"
#include "test_files.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/occupancy.hpp"
#include "vfix/perception/dataset.hpp"

namespace {

using vfix::test::run_vfix;

struct ClassLine {
  double recall = NAN, precision = NAN, mean_mm = NAN, max_mm = NAN;
};

// Parses "evaluate <class> recall R precision P mean_error_mm M max_error_mm X ..." lines.
std::map<std::string, ClassLine> evaluation(const std::string& out) {
  std::map<std::string, ClassLine> lines;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string w, cls, k;
    if (!(words >> w) || w != "evaluate" || !(words >> cls)) continue;
    ClassLine c;
    while (words >> k) {
      double v;
      if (k == "recall" && words >> v) c.recall = v;
      if (k == "precision" && words >> v) c.precision = v;
      if (k == "mean_error_mm" && words >> v) c.mean_mm = v;
      if (k == "max_error_mm" && words >> v) c.max_mm = v;
    }
    lines[cls] = c;
  }
  return lines;
}

class BundledDataset : public ::testing::TestWithParam<std::string> {};

TEST_P(BundledDataset, FindsEveryPartWithinTheIssuesErrors) {
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/" + GetParam();
  const auto out = std::filesystem::temp_directory_path() / ("vfix_detect_" + GetParam());
  std::filesystem::remove_all(out);
  const auto r = run_vfix("detect " + dataset + " --out " + out.string() + " --evaluate");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto scores = evaluation(r.out);
  ASSERT_TRUE(scores.count("bolt") && scores.count("fixture")) << r.out;
  EXPECT_EQ(scores.at("bolt").recall, 1.0) << r.out;
  EXPECT_EQ(scores.at("bolt").precision, 1.0) << r.out;
  EXPECT_LE(scores.at("bolt").mean_mm, 1.0) << r.out;
  EXPECT_EQ(scores.at("fixture").recall, 1.0) << r.out;
  EXPECT_EQ(scores.at("fixture").precision, 1.0) << r.out;
  EXPECT_LE(scores.at("fixture").mean_mm, 2.0) << r.out;

  // The files the issue names.
  std::ifstream parts(out / "parts.csv"), timing(out / "timing.csv");
  std::string header;
  std::getline(parts, header);
  EXPECT_EQ(header, "stamp,track_id,class,x,y,z");
  std::getline(timing, header);
  EXPECT_EQ(header.rfind("stamp,", 0), 0u);
  EXPECT_NE(header.find("disparity_ms"), std::string::npos);
  EXPECT_NE(header.find("total_ms"), std::string::npos);
  int timing_rows = 0;
  for (std::string row; std::getline(timing, row);) ++timing_rows;
  EXPECT_EQ(timing_rows, static_cast<int>(vfix::perception::load_dataset(dataset).frames.size()));
  EXPECT_TRUE(std::filesystem::exists(out / "overlay" / "000000.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "disparity" / "000002.png"));
}

// In every bundled dataset bolt 1 is moved before a later frame: its track jumps with it, the
// other parts keep their ids over all frames.
TEST_P(BundledDataset, TrackIdsAreStableAndFollowAMovedBolt) {
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/" + GetParam();
  const auto out = std::filesystem::temp_directory_path() / ("vfix_track_" + GetParam());
  const auto r = run_vfix("detect " + dataset + " --out " + out.string() + " --no-images");
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream parts(out / "parts.csv");
  std::string row;
  std::getline(parts, row);
  std::map<double, std::map<int, std::string>> ids_by_stamp;  // stamp -> track id -> class
  while (std::getline(parts, row)) {
    std::istringstream in(row);
    std::string stamp, id, cls;
    std::getline(in, stamp, ',');
    std::getline(in, id, ',');
    std::getline(in, cls, ',');
    ids_by_stamp[std::stod(stamp)][std::stoi(id)] = cls;
  }
  ASSERT_GE(ids_by_stamp.size(), 3u);
  const auto& first = ids_by_stamp.begin()->second;
  const auto& second = std::next(ids_by_stamp.begin())->second;
  EXPECT_EQ(first, second) << "the same parts under the same ids in frames 0 and 1";
  int kept = 0;
  for (const auto& [id, cls] : ids_by_stamp.rbegin()->second) kept += first.count(id);
  EXPECT_GE(kept, static_cast<int>(first.size()) - 1) << "at most the moved bolt changes id";
}

INSTANTIATE_TEST_SUITE_P(Data, BundledDataset, ::testing::Values("table_a", "close_b", "tilted_c"));

}  // namespace

namespace {

// The occupancy octree of the scene above the table: occupied where the parts and the distractors
// stand, and, once the known parts are cut out, a repulsive fixture from the distractors only.
TEST(CliDetectOctree, WritesTheSceneAboveTheTable) {
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/tilted_c";
  const auto out = std::filesystem::temp_directory_path() / "vfix_detect_octree";
  std::filesystem::remove_all(out);
  const auto r = vfix::test::run_vfix("detect " + dataset + " --out " + out.string() + " --octree 0 --no-images");
  ASSERT_EQ(r.status, 0) << r.out;
  octomap::OcTree tree(0.005);
  ASSERT_TRUE(tree.readBinary((out / "octree_000000.bt").string()));
  const auto truth = vfix::perception::load_dataset(dataset).ground_truth;
  vfix::constraints::PartSet parts;
  for (const auto& g : truth) {
    if (g.stamp_s != 0.0) continue;
    // Something occupied within a centimetre of every part's reference point.
    bool near = false;
    for (const auto& c : vfix::constraints::occupied_voxel_centres(tree)) near |= (c - g.p_base).norm() < 0.01;
    EXPECT_TRUE(near) << g.class_name << " " << g.id;
    vfix::constraints::Part p;
    p.track_id = g.id;
    p.class_name = g.class_name;
    p.p_base = g.p_base;
    parts.parts.push_back(p);
  }
  vfix::constraints::FixtureSetBuilder builder(vfix::constraints::TaskConfig::defaults());
  const auto with_tree = builder.build(parts, &tree);
  const auto without = builder.build(parts);
  ASSERT_TRUE(with_tree->has_occupancy()) << "the distractor is left after the parts are cut out";
  for (const auto& part : parts.parts) {
    const Eigen::Vector3d above = part.p_base + Eigen::Vector3d(0, 0, 0.012);
    EXPECT_LT((with_tree->force(above, vfix::constraints::TaskState::free()) -
               without->force(above, vfix::constraints::TaskState::free())).norm(), 0.05)
        << "no occupancy push right above part " << part.track_id;
  }
}

}  // namespace

namespace {

// With a CAD model for bolts in the task file, every bolt gets a pose standing upright near its
// measured top, written to poses.csv.
TEST(CliDetectCad, BoltsGetAnUprightPoseFromTheirModel) {
  const std::string task = vfix::test::write_temp_file(
      "cad_task.yaml", "perception:\n  cad_models:\n    bolt: {file: " + std::string(VFIX_DATA_DIR) + "/models/bolt_m10x40.stl}\n");
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/table_a";
  const auto out = std::filesystem::temp_directory_path() / "vfix_detect_cad";
  std::filesystem::remove_all(out);
  const auto r = vfix::test::run_vfix("detect " + dataset + " --task " + task + " --out " + out.string() + " --no-images");
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream poses(out / "poses.csv");
  std::string row;
  std::getline(poses, row);
  EXPECT_EQ(row, "stamp,track_id,class,tx,ty,tz,qx,qy,qz,qw,rmse_mm,inlier_ratio");
  int rows = 0, fixture_rows = 0;
  while (std::getline(poses, row)) {
    if (row.find(",fixture,") != std::string::npos) {  // posed from its footprint, not registered
      EXPECT_EQ(row.substr(row.size() - 2), ",,") << row;
      ++fixture_rows;
      continue;
    }
    std::istringstream in(row);
    std::vector<double> v;
    std::string field;
    for (int i = 0; std::getline(in, field, ','); ++i)
      if (i != 2) v.push_back(std::stod(field));
    ASSERT_EQ(v.size(), 11u) << row;
    const Eigen::Quaterniond q(v[8], v[5], v[6], v[7]);
    const double tilt = std::acos(std::min(1.0, (q.normalized() * Eigen::Vector3d::UnitZ()).z()));
    EXPECT_LT(tilt, 0.35) << "standing, not lying: " << row;
    EXPECT_LT(v[9], 4.0) << "rmse [mm]: " << row;
    ++rows;
  }
  const int frames = static_cast<int>(vfix::perception::load_dataset(dataset).frames.size());
  EXPECT_EQ(rows, 4 * frames) << "4 bolts in every frame";
  EXPECT_EQ(fixture_rows, frames);
  const auto bad = vfix::test::run_vfix("detect " + dataset + " --task " +
                                        vfix::test::write_temp_file("bad_cad.yaml", "perception:\n  cad_models:\n    bolt: {file: nope.stl}\n") +
                                        " --out " + out.string());
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.out.find("nope.stl does not exist"), std::string::npos) << bad.out;
}

}  // namespace
