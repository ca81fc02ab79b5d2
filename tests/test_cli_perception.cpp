// `vfix eval-stereo` and `vfix calibrate` end to end on opencv-doc's real images.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

#include "cli_runner.hpp"
#include "test_files.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace {

using vfix::test::field;
using vfix::test::run_vfix;
const std::string kData = VFIX_OPENCV_DATA;

TEST(CliEvalStereo, PrintsScoresThatBeatTheReferenceOnAloe) {
  const auto r = run_vfix("eval-stereo " + kData + "/aloeL.jpg " + kData + "/aloeR.jpg " + kData + "/aloeGT.png");
  ASSERT_EQ(r.status, 0) << r.out;
  const double bad1 = field(r.out, "bad1"), bad2 = field(r.out, "bad2"), density = field(r.out, "density");
  ASSERT_FALSE(std::isnan(bad1) || std::isnan(bad2) || std::isnan(density)) << r.out;
  EXPECT_LE(bad2, 2.8);
  EXPECT_GE(density, 72.0);
  EXPECT_GT(bad1, bad2);
  // Another matcher through the options: BM is sparser.
  const auto bm = run_vfix("eval-stereo --algorithm bm --block-size 9 " + kData + "/aloeL.jpg " + kData +
                           "/aloeR.jpg " + kData + "/aloeGT.png");
  ASSERT_EQ(bm.status, 0) << bm.out;
  EXPECT_LT(field(bm.out, "density"), density);
}

TEST(CliEvalStereo, ErrorsAreClear) {
  auto r = run_vfix("eval-stereo --algorithm census " + kData + "/aloeL.jpg " + kData + "/aloeR.jpg " + kData +
                    "/aloeGT.png");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("census"), std::string::npos) << r.out;
  r = run_vfix("eval-stereo " + kData + "/aloeL.jpg " + kData + "/left01.jpg " + kData + "/aloeGT.png");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("one size"), std::string::npos) << r.out;
}

TEST(CliCalibrate, WritesBothFormatsAndBeatsTheSample) {
  std::ostringstream csv;
  csv << "left,right\n";
  for (const char* i : {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"}) {
    csv << kData << "/left" << i << ".jpg," << kData << "/right" << i << ".jpg\n";
  }
  const std::string pairs = vfix::test::write_temp_file("cli_pairs.csv", csv.str());
  const auto out = std::filesystem::temp_directory_path() / "vfix_cli_calib";
  std::filesystem::remove_all(out);
  const auto r = run_vfix("calibrate --pairs " + pairs + " --board 9x6 --square 0.025 --out " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_LE(field(r.out, "rms_px"), 0.634) << r.out;
  EXPECT_LE(field(r.out, "epipolar_px"), 0.445) << r.out;
  const auto ros = vfix::perception::load_ros_stereo((out / "left.yaml").string(), (out / "right.yaml").string());
  const auto cv_files =
      vfix::perception::load_opencv_stereo((out / "intrinsics.yml").string(), (out / "extrinsics.yml").string());
  EXPECT_EQ(ros.left.image_size, cv::Size(640, 480));
  EXPECT_NEAR(ros.baseline_m(), cv_files.baseline_m(), 1e-9);
  EXPECT_GT(ros.baseline_m(), 0.05);
  EXPECT_LT(ros.baseline_m(), 0.15) << "the sample's rig: a few centimetres with 25 mm squares";
}

TEST(CliCalibrate, BadBoardIsAnError) {
  const std::string pairs = vfix::test::write_temp_file("one_pair.csv", "left,right\na.png,b.png\n");
  const auto r = run_vfix("calibrate --pairs " + pairs + " --board 9by6 --out /tmp/vfix_never");
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("--board 9by6"), std::string::npos) << r.out;
}

TEST(CliRenderDataset, WritesADatasetTheReaderLoads) {
  const auto out = std::filesystem::temp_directory_path() / "vfix_cli_render";
  std::filesystem::remove_all(out);
  const auto r =
      run_vfix("render-dataset --out " + out.string() + " --frames 3 --size 320x240 --seed 4 --move-bolt-at 2");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto ds = vfix::perception::load_dataset(out.string());
  ASSERT_EQ(ds.frames.size(), 3u);
  EXPECT_TRUE(ds.has_camera_poses);
  EXPECT_TRUE(ds.calibration.already_rectified()) << "an ideal pinhole pair";
  EXPECT_EQ(ds.calibration.left.image_size, cv::Size(320, 240));
  // Ground truth per frame: bolts and one fixture; bolt 1 moves at frame 2, the others stay.
  std::map<int, std::vector<Eigen::Vector3d>> by_id;
  int fixtures = 0;
  for (const auto& p : ds.ground_truth) {
    by_id[p.id].push_back(p.p_base);
    fixtures += p.class_name == "fixture";
  }
  EXPECT_EQ(fixtures, 3);
  ASSERT_TRUE(by_id.count(1));
  ASSERT_EQ(by_id[1].size(), 3u);
  EXPECT_LT((by_id[1][0] - by_id[1][1]).norm(), 1e-9);
  EXPECT_GT((by_id[1][1] - by_id[1][2]).norm(), 0.01);
  EXPECT_LT((by_id[2][0] - by_id[2][2]).norm(), 1e-9);
  // The camera moved a little between frames (eye-in-hand), a few millimetres to centimetres.
  const double moved = (ds.frames[0].T_base_camera->translation() - ds.frames[1].T_base_camera->translation()).norm();
  EXPECT_GT(moved, 1e-4);
  EXPECT_LT(moved, 0.05);
}

}  // namespace
