// vfix on ROS 1 bags as a user runs it: a rendered sequence written as a bag beside its folder,
// detected from both.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"

namespace {

namespace fs = std::filesystem;
using vfix::test::run_vfix;

struct Row {
  double stamp = 0;
  std::string track_id, class_name;
  double x = 0, y = 0, z = 0;
};

std::vector<Row> read_parts(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "stamp,track_id,class,x,y,z") << path;
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Row r;
    std::string field;
    std::getline(s, field, ',');
    r.stamp = std::stod(field);
    std::getline(s, r.track_id, ',');
    std::getline(s, r.class_name, ',');
    for (double* v : {&r.x, &r.y, &r.z}) {
      std::getline(s, field, ',');
      *v = std::stod(field);
    }
    rows.push_back(r);
  }
  return rows;
}

/// One rendered sequence with its bag, shared by the tests (rendering is the slow part).
const fs::path& rendered() {
  static const fs::path dir = [] {
    // One folder per test process: CTest runs these tests as processes of their own, side by side.
    const fs::path d = fs::temp_directory_path() / ("vfix_cli_bag_" + std::to_string(getpid()));
    fs::remove_all(d);
    const auto r =
        run_vfix("render-dataset --out " + d.string() + " --frames 2 --seed 4 --bag " + (d / "sequence.bag").string());
    EXPECT_EQ(r.status, 0) << r.out;
    return d;
  }();
  return dir;
}

TEST(CliBag, DetectOnTheRenderedBagFindsWhatItFindsInTheFolder) {
  const fs::path out_folder = fs::temp_directory_path() / ("vfix_cli_bag_folder_" + std::to_string(getpid())),
                 out_bag = fs::temp_directory_path() / ("vfix_cli_bag_bag_" + std::to_string(getpid()));
  const auto a = run_vfix("detect " + rendered().string() + " --no-images --out " + out_folder.string());
  ASSERT_EQ(a.status, 0) << a.out;
  EXPECT_NE(a.out.find("task.yaml (the dataset's own"), std::string::npos) << a.out;
  // A bag carries no task: the folder's own (its fixture's size) is named.
  const auto b = run_vfix("detect " + (rendered() / "sequence.bag").string() + " --task " +
                          (rendered() / "task.yaml").string() + " --no-images --out " + out_bag.string());
  ASSERT_EQ(b.status, 0) << b.out;
  EXPECT_NE(b.out.find("detect: 2 frames of"), std::string::npos) << b.out;
  const auto folder = read_parts(out_folder / "parts.csv"), bag = read_parts(out_bag / "parts.csv");
  ASSERT_EQ(folder.size(), bag.size());
  bool bolt = false, fixture = false;
  for (std::size_t i = 0; i < folder.size(); ++i) {
    // The bag's header stamps are the folder's plus one second; the pixels are the same, the
    // camera pose the same up to rounding through the tf chain.
    EXPECT_NEAR(bag[i].stamp, folder[i].stamp + 1.0, 1e-9);
    EXPECT_EQ(bag[i].track_id, folder[i].track_id);
    EXPECT_EQ(bag[i].class_name, folder[i].class_name);
    EXPECT_NEAR(bag[i].x, folder[i].x, 1e-6);
    EXPECT_NEAR(bag[i].y, folder[i].y, 1e-6);
    EXPECT_NEAR(bag[i].z, folder[i].z, 1e-6);
    bolt |= folder[i].class_name == "bolt";
    fixture |= folder[i].class_name == "fixture";
  }
  EXPECT_TRUE(bolt && fixture) << "the comparison needs both kinds of part";
  std::ifstream timing(out_bag / "timing.csv");
  std::string header, first;
  std::getline(timing, header);
  std::getline(timing, first);
  EXPECT_EQ(first.rfind("1.000000000,", 0), 0u) << first;  // the stamp exactly as recorded
}

// A bag written as a user's own script would, with ROS's Python rosbag library: rgb8 images, each
// camera in an optical frame of its own, the left camera's pose straight from base_link on /tf,
// other stamps. vfix reads it as it reads its own.
TEST(CliBag, ABagWrittenWithRosPythonLibraryGivesTheFolderResults) {
  const fs::path dir = fs::temp_directory_path() / ("vfix_cli_bag_python_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "ppm" / "images");
  std::ifstream frames(rendered() / "frames.csv");
  std::string line;
  std::getline(frames, line);
  while (std::getline(frames, line)) {
    std::istringstream row(line);
    std::string stamp, left, right;
    std::getline(row, stamp, ',');
    std::getline(row, left, ',');
    std::getline(row, right, ',');
    for (const std::string& image : {left, right}) {
      const cv::Mat pixels = cv::imread((rendered() / image).string(), cv::IMREAD_COLOR);
      ASSERT_FALSE(pixels.empty()) << image;
      ASSERT_TRUE(cv::imwrite((dir / "ppm" / fs::path(image).replace_extension(".ppm")).string(), pixels));
    }
  }
  const fs::path bag = dir / "python.bag";
  const std::string write = std::string("/usr/bin/python3 ") + VFIX_TEST_SUPPORT_DIR + "/bag_from_dataset.py " +
                            rendered().string() + " " + (dir / "ppm").string() + " " + bag.string() + " 100 2>&1";
  ASSERT_EQ(std::system(write.c_str()), 0) << write;
  const auto folder_run = run_vfix("detect " + rendered().string() + " --no-images --out " + (dir / "folder").string());
  ASSERT_EQ(folder_run.status, 0) << folder_run.out;
  const auto bag_run = run_vfix("detect " + bag.string() + " --task " + (rendered() / "task.yaml").string() +
                                " --no-images --out " + (dir / "bag").string());
  ASSERT_EQ(bag_run.status, 0) << bag_run.out;
  EXPECT_NE(bag_run.out.find("detect: 2 frames of"), std::string::npos) << bag_run.out;
  const auto folder = read_parts(dir / "folder" / "parts.csv"), from_bag = read_parts(dir / "bag" / "parts.csv");
  ASSERT_EQ(folder.size(), from_bag.size()) << bag_run.out;
  ASSERT_FALSE(folder.empty());
  for (std::size_t i = 0; i < folder.size(); ++i) {
    // The same pixels (rgb8 back to BGR) and the same camera pose, through tf's quaternion.
    EXPECT_NEAR(from_bag[i].stamp, folder[i].stamp + 100.0, 1e-6);
    EXPECT_EQ(from_bag[i].class_name, folder[i].class_name);
    EXPECT_LT(std::hypot(from_bag[i].x - folder[i].x, from_bag[i].y - folder[i].y, from_bag[i].z - folder[i].z), 1e-5)
        << from_bag[i].class_name << " " << from_bag[i].track_id;
  }
}

TEST(CliBag, AMissingTopicIsNamedWithTheOptionThatNamesAnother) {
  const auto r =
      run_vfix("detect " + (rendered() / "sequence.bag").string() + " --left-image /camera/left/image --out " +
               (fs::temp_directory_path() / ("vfix_cli_bag_x_" + std::to_string(getpid()))).string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("no topic /camera/left/image"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/stereo/left/image_raw [sensor_msgs/Image]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--left-image"), std::string::npos) << r.out;
}

TEST(CliBag, AnUnknownBaseFrameListsTheFramesTfHas) {
  const auto r = run_vfix("detect " + (rendered() / "sequence.bag").string() + " --base-frame world --out " +
                          (fs::temp_directory_path() / ("vfix_cli_bag_x_" + std::to_string(getpid()))).string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("'world' (--base-frame)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("tool0"), std::string::npos) << r.out;
}

TEST(CliBag, BagOptionsOnAFolderAndEvaluateOnABagAreRefused) {
  const std::string x = (fs::temp_directory_path() / ("vfix_cli_bag_x_" + std::to_string(getpid()))).string();
  const auto folder = run_vfix("detect " + rendered().string() + " --left-image /x --out " + x);
  EXPECT_NE(folder.status, 0);
  EXPECT_NE(folder.out.find("--left-image applies to a bag"), std::string::npos) << folder.out;
  const auto evaluate = run_vfix("detect " + (rendered() / "sequence.bag").string() + " --evaluate --out " + x);
  EXPECT_NE(evaluate.status, 0);
  EXPECT_NE(evaluate.out.find("carries no ground truth"), std::string::npos) << evaluate.out;
}

}  // namespace
