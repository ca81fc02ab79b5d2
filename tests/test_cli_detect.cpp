// `vfix detect` end to end on the bundled datasets: the accuracy the perception issue asks for.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>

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

// Every bolt and the fixture found, nothing else, within these mean errors [mm].
void expect_every_part(const std::map<std::string, ClassLine>& scores, const std::string& out, double bolt_mean_mm,
                       double fixture_mean_mm) {
  ASSERT_TRUE(scores.count("bolt") && scores.count("fixture")) << out;
  EXPECT_EQ(scores.at("bolt").recall, 1.0) << out;
  EXPECT_EQ(scores.at("bolt").precision, 1.0) << out;
  EXPECT_LE(scores.at("bolt").mean_mm, bolt_mean_mm) << out;
  EXPECT_EQ(scores.at("fixture").recall, 1.0) << out;
  EXPECT_EQ(scores.at("fixture").precision, 1.0) << out;
  EXPECT_LE(scores.at("fixture").mean_mm, fixture_mean_mm) << out;
}

class BundledDataset : public ::testing::TestWithParam<std::string> {};

TEST_P(BundledDataset, FindsEveryPartWithinTheIssuesErrors) {
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/" + GetParam();
  const auto out = std::filesystem::temp_directory_path() / ("vfix_detect_" + GetParam());
  std::filesystem::remove_all(out);
  const auto r = run_vfix("detect " + dataset + " --out " + out.string() + " --evaluate");
  ASSERT_EQ(r.status, 0) << r.out;
  expect_every_part(evaluation(r.out), r.out, 1.0, 2.0);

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
struct Sighting {
  int id = 0;
  std::string class_name;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

// stamp -> rows of a CSV with columns stamp,id,class,x,y,z (parts.csv and ground_truth.csv).
std::map<double, std::vector<Sighting>> read_sightings(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string row;
  std::getline(in, row);
  std::map<double, std::vector<Sighting>> by_stamp;
  while (std::getline(in, row)) {
    std::istringstream line(row);
    std::string stamp, id, cls, x, y, z;
    std::getline(line, stamp, ',');
    std::getline(line, id, ',');
    std::getline(line, cls, ',');
    std::getline(line, x, ',');
    std::getline(line, y, ',');
    std::getline(line, z, ',');
    by_stamp[std::stod(stamp)].push_back(
        {std::stoi(id), cls, Eigen::Vector3d(std::stod(x), std::stod(y), std::stod(z))});
  }
  return by_stamp;
}

const Sighting* nearest(const std::vector<Sighting>& rows, const Eigen::Vector3d& p) {
  const Sighting* best = nullptr;
  for (const Sighting& s : rows)
    if (!best || (s.p - p).norm() < (best->p - p).norm()) best = &s;
  return best;
}

TEST_P(BundledDataset, TrackIdsAreStableAndFollowAMovedBolt) {
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/" + GetParam();
  const auto out = std::filesystem::temp_directory_path() / ("vfix_track_" + GetParam());
  const auto r = run_vfix("detect " + dataset + " --out " + out.string() + " --no-images");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto found = read_sightings(out / "parts.csv");
  const auto truth = read_sightings(std::filesystem::path(dataset) / "ground_truth.csv");
  ASSERT_GE(found.size(), 3u);
  ASSERT_EQ(found.begin()->first, truth.begin()->first);
  ASSERT_EQ(found.rbegin()->first, truth.rbegin()->first);

  // The bolt the dataset moves: the ground-truth part farthest from where it started.
  const auto& truth_first = truth.begin()->second;
  const auto& truth_last = truth.rbegin()->second;
  const Sighting* moved = nullptr;
  double moved_by = 0;
  for (const Sighting& a : truth_first)
    for (const Sighting& b : truth_last)
      if (a.id == b.id && (b.p - a.p).norm() > moved_by) {
        moved_by = (b.p - a.p).norm();
        moved = &b;
      }
  ASSERT_NE(moved, nullptr);
  ASSERT_GT(moved_by, 0.005) << "the dataset moves a bolt between its first and last frame";
  const Eigen::Vector3d moved_from = [&] {
    for (const Sighting& a : truth_first)
      if (a.id == moved->id) return a.p;
    return Eigen::Vector3d(Eigen::Vector3d::Zero());
  }();

  // Every part that stayed keeps its track id from the first frame to the last.
  const auto& first = found.begin()->second;
  const auto& last = found.rbegin()->second;
  for (const Sighting& a : truth_first) {
    if (a.id == moved->id) continue;
    const Sighting* f0 = nearest(first, a.p);
    const Sighting* f1 = nearest(last, a.p);
    ASSERT_TRUE(f0 && f1);
    ASSERT_LT((f0->p - a.p).norm(), 0.003) << "part " << a.id << " not found in the first frame";
    ASSERT_LT((f1->p - a.p).norm(), 0.003) << "part " << a.id << " not found in the last frame";
    EXPECT_EQ(f0->id, f1->id) << "part " << a.id << " changed track id";
  }
  // The moved bolt is tracked where it went, and nothing is left where it was.
  const Sighting* there = nearest(last, moved->p);
  ASSERT_NE(there, nullptr);
  EXPECT_LT((there->p - moved->p).norm(), 0.003) << "the moved bolt is not tracked at its new place";
  EXPECT_EQ(there->class_name, "bolt");
  const Sighting* left_behind = nearest(last, moved_from);
  EXPECT_GT((left_behind->p - moved_from).norm(), 0.5 * moved_by) << "a track stayed where the bolt was";
}

INSTANTIATE_TEST_SUITE_P(Data, BundledDataset, ::testing::Values("table_a", "close_b", "tilted_c"));

}  // namespace

namespace {

// Long M14 and M16 bolts, beyond the default task's 64 mm: the dataset's task says how long its
// bolts are, as their user would, and with it they are found; with the default task they are not.
TEST(CliDetectWiderWorld, LongM14AndM16BoltsAreFoundWithTheLengthsTheDatasetsTaskStates) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("vfix_detect_long_bolts_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto render = run_vfix("render-dataset --out " + (dir / "data").string() +
                               " --seed 5 --frames 1 --head-down-share 0 --bolt-sizes 14 16 --bolt-length 0.07 0.08");
  ASSERT_EQ(render.status, 0) << render.out;
  std::ifstream task(dir / "data" / "task.yaml");
  std::stringstream text;
  text << task.rdbuf();
  EXPECT_NE(text.str().find("bolt_max_height_m: 0.0840"), std::string::npos) << text.str();
  const auto own = run_vfix("detect " + (dir / "data").string() + " --out " + (dir / "own").string() +
                            " --evaluate --no-images --explain");
  ASSERT_EQ(own.status, 0) << own.out;
  const auto scores = evaluation(own.out);
  EXPECT_GE(scores.at("bolt").recall, 0.99) << own.out;
  EXPECT_GE(scores.at("bolt").precision, 0.99) << own.out;
  const auto defaults =
      run_vfix("detect " + (dir / "data").string() + " --task " + VFIX_DATA_DIR + "/tasks/pick_and_place.yaml --out " +
               (dir / "defaults").string() + " --evaluate --no-images");
  ASSERT_EQ(defaults.status, 0) << defaults.out;
  EXPECT_LT(evaluation(defaults.out).at("bolt").recall, 0.5) << "taller than the default task's bolts\n"
                                                             << defaults.out;
}

// A rendered scene of bolts standing on their heads, thread up, with bare steel ends, and a
// fixture block of another size than the teleoperation world's (76 x 38 x 25 mm).
TEST(CliDetectWiderWorld, BoltsOnTheirHeadsAndAFixtureOfItsOwnSizeAreFound) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("vfix_detect_head_down_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto render = run_vfix("render-dataset --out " + (dir / "data").string() +
                               " --seed 3 --frames 2 --head-down-share 1 --stamped-share 0");
  ASSERT_EQ(render.status, 0) << render.out;
  ASSERT_NE(render.out.find("3 bolts (3 head down, 0 stamped)"), std::string::npos) << render.out;
  std::ifstream kinds(dir / "data" / "scene_parts.csv");
  std::string row;
  std::getline(kinds, row);
  ASSERT_EQ(row, "id,class,kind,top_diameter_mm,height_mm,x,y,z");
  std::getline(kinds, row);
  EXPECT_NE(row.find(",bolt,head_down_plain,"), std::string::npos) << row;

  // The dataset's own task.yaml: the block's true size.
  const auto own = run_vfix("detect " + (dir / "data").string() + " --out " + (dir / "own").string() +
                            " --evaluate --no-images --explain");
  ASSERT_EQ(own.status, 0) << own.out;
  EXPECT_NE(own.out.find("task.yaml (the dataset's own"), std::string::npos) << own.out;
  auto scores = evaluation(own.out);
  expect_every_part(scores, own.out, 1.0, 1.0);
  EXPECT_LE(scores.at("fixture").max_mm, 1.0) << own.out;
  std::ifstream sightings(dir / "own" / "evaluation.csv");
  std::getline(sightings, row);
  EXPECT_EQ(row, "class,outcome,truth_id,error_mm");
  int found = 0;
  while (std::getline(sightings, row)) found += row.rfind("bolt,found,", 0) == 0;
  EXPECT_EQ(found, 6) << "three bolts in two frames";
  // --explain: each bolt found is an accepted row; every other row names where and why it was turned down.
  std::ifstream tests(dir / "own" / "bolt_tests.csv");
  std::getline(tests, row);
  EXPECT_EQ(row, "stamp,stage,reason,x,y,z,height_m,top_width_m,shoulder_m,fill,rectangularity,profile");
  int accepted = 0;
  while (std::getline(tests, row)) {
    std::stringstream cells(row);
    std::string stamp, stage, reason;
    std::getline(cells, stamp, ',');
    std::getline(cells, stage, ',');
    std::getline(cells, reason, ',');
    if (stage == "accepted") {
      ++accepted;
      EXPECT_EQ(reason, "\"\"") << row;
      continue;
    }
    EXPECT_TRUE(stage == "coarse" || stage == "under_another" || stage == "under_wider" || stage == "fine" ||
                stage == "above_head" || stage == "view_edge")
        << row;
    EXPECT_GT(reason.size(), 4u) << row;
  }
  EXPECT_EQ(accepted, 6) << "the bolts found";

  // A task stating the teleoperation world's block (60 x 45 x 30 mm): the height is measured.
  const std::string wrong = vfix::test::write_temp_file(
      "wrong_block.yaml",
      "perception:\n  fixture_length_m: 0.06\n  fixture_width_m: 0.045\n  fixture_height_m: 0.03\n");
  const auto stated = run_vfix("detect " + (dir / "data").string() + " --task " + wrong + " --out " +
                               (dir / "stated").string() + " --evaluate --no-images");
  ASSERT_EQ(stated.status, 0) << stated.out;
  scores = evaluation(stated.out);
  ASSERT_TRUE(scores.count("fixture")) << stated.out;
  EXPECT_EQ(scores.at("fixture").recall, 1.0) << stated.out;
  EXPECT_LE(scores.at("fixture").max_mm, 1.0) << stated.out;
  fs::remove_all(dir);
}

// A bolt on its head whose shank's end the coarse grid found too sparse to centre the fine region
// on (seed 45 of the tuning scenes, its second frame): the fine test turns that candidate down,
// and the look above the head on the table under it finds the shank's end.
TEST(CliDetectWiderWorld, ABoltOnItsHeadIsMeasuredAboveItsHeadWhenItsShanksCandidateFails) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("vfix_detect_above_head_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto render = run_vfix("render-dataset --out " + (dir / "data").string() + " --seed 45 --frames 2");
  ASSERT_EQ(render.status, 0) << render.out;
  const auto detect = run_vfix("detect " + (dir / "data").string() + " --out " + (dir / "out").string() +
                               " --evaluate --no-images --explain");
  ASSERT_EQ(detect.status, 0) << detect.out;
  std::ifstream kinds(dir / "data" / "scene_parts.csv");
  std::string row;
  bool head_down = false;
  while (std::getline(kinds, row)) head_down |= row.rfind("3,bolt,head_down", 0) == 0;
  ASSERT_TRUE(head_down) << "bolt 3 of this scene stands on its head";
  std::ifstream sightings(dir / "out" / "evaluation.csv");
  int found = 0;
  while (std::getline(sightings, row)) found += row.rfind("bolt,found,3,", 0) == 0;
  EXPECT_EQ(found, 2) << "bolt 3 in both frames\n" << detect.out;
  std::ifstream tests(dir / "out" / "bolt_tests.csv");
  int looked_above = 0;
  while (std::getline(tests, row)) looked_above += row.find("looked above if that one fails") != std::string::npos;
  EXPECT_GE(looked_above, 1);
  fs::remove_all(dir);
}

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
               without->force(above, vfix::constraints::TaskState::free()))
                  .norm(),
              0.05)
        << "no occupancy push right above part " << part.track_id;
  }
}

}  // namespace

namespace {

// With a CAD model for bolts in the task file, every bolt gets a pose standing upright near its
// measured top, written to poses.csv.
TEST(CliDetectCad, BoltsGetAnUprightPoseFromTheirModel) {
  const std::string task = vfix::test::write_temp_file(
      "cad_task.yaml",
      "perception:\n  cad_models:\n    bolt: {file: " + std::string(VFIX_DATA_DIR) + "/models/bolt_m10x40.stl}\n");
  const std::string dataset = std::string(VFIX_DATA_DIR) + "/datasets/table_a";
  const auto out = std::filesystem::temp_directory_path() / "vfix_detect_cad";
  std::filesystem::remove_all(out);
  const auto r =
      vfix::test::run_vfix("detect " + dataset + " --task " + task + " --out " + out.string() + " --no-images");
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
  const auto bad = vfix::test::run_vfix(
      "detect " + dataset + " --task " +
      vfix::test::write_temp_file("bad_cad.yaml", "perception:\n  cad_models:\n    bolt: {file: nope.stl}\n") +
      " --out " + out.string());
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.out.find("nope.stl does not exist"), std::string::npos) << bad.out;
}

}  // namespace
