#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "vfix/perception/dataset.hpp"

namespace vfix::perception {
namespace {

namespace fs = std::filesystem;

// A minimal dataset folder: calibration, one frame, optional extras.
struct TempDataset {
  fs::path dir;
  explicit TempDataset(const std::string& name) : dir(fs::temp_directory_path() / "vfix_test_datasets" / name) {
    fs::remove_all(dir);
    fs::create_directories(dir / "calib");
    fs::create_directories(dir / "images");
    CameraInfo c;
    c.image_size = cv::Size(64, 48);
    c.K = cv::Matx33d(50, 0, 32, 0, 50, 24, 0, 0, 1);
    c.D.assign(5, 0.0);
    c.P = cv::Matx34d(50, 0, 32, 0, 0, 50, 24, 0, 0, 0, 1, 0);
    write_ros_camera_info(c, (dir / "calib/left.yaml").string());
    c.P(0, 3) = -50 * 0.06;
    write_ros_camera_info(c, (dir / "calib/right.yaml").string());
    write("images/l.png", "x");
    write("images/r.png", "x");
    write("frames.csv", "stamp,left,right\n0.5,images/l.png,images/r.png\n");
  }
  void write(const std::string& file, const std::string& text) const { std::ofstream(dir / file) << text; }
  std::string error() const {
    try {
      load_dataset(dir.string());
    } catch (const std::exception& e) {
      return e.what();
    }
    return "";
  }
};

TEST(Dataset, ReadsFramesPosesAndGroundTruth) {
  TempDataset d("ok");
  d.write("camera_poses.txt", "# comment\n0.5 0.1 0.2 0.3 0 0 0 1\n");
  d.write("ground_truth.csv", "stamp,id,class,x,y,z\n0.5,1,bolt,0.5,0.0,0.05\n");
  const Dataset ds = load_dataset(d.dir.string());
  ASSERT_EQ(ds.frames.size(), 1u);
  EXPECT_TRUE(ds.has_camera_poses);
  ASSERT_TRUE(ds.frames[0].T_base_camera.has_value());
  EXPECT_NEAR(ds.frames[0].T_base_camera->translation().y(), 0.2, 1e-12);
  EXPECT_TRUE(fs::path(ds.frames[0].left_path).is_absolute());
  ASSERT_EQ(ds.ground_truth.size(), 1u);
  EXPECT_EQ(ds.ground_truth[0].class_name, "bolt");
  EXPECT_TRUE(ds.calibration.already_rectified());
}

TEST(Dataset, WithoutPosesResultsStayInTheCameraFrame) {
  TempDataset d("no_poses");
  const Dataset ds = load_dataset(d.dir.string());
  EXPECT_FALSE(ds.has_camera_poses);
  EXPECT_FALSE(ds.frames[0].T_base_camera.has_value());
}

TEST(Dataset, ErrorsNameFileLineAndField) {
  {
    TempDataset d("bad_header");
    d.write("frames.csv", "time,left,right\n");
    EXPECT_NE(d.error().find("frames.csv:1: expected the header stamp,left,right"), std::string::npos) << d.error();
  }
  {
    TempDataset d("missing_image");
    d.write("frames.csv", "stamp,left,right\n0,images/l.png,images/nope.png\n");
    EXPECT_NE(d.error().find("frames.csv:2: image"), std::string::npos) << d.error();
    EXPECT_NE(d.error().find("nope.png does not exist"), std::string::npos) << d.error();
  }
  {
    TempDataset d("bad_pose");
    d.write("camera_poses.txt", "0.5 0.1 0.2 0.3 0 0 0\n");
    EXPECT_NE(d.error().find("camera_poses.txt:1: expected 8 numbers"), std::string::npos) << d.error();
    d.write("camera_poses.txt", "0.5 0.1 0.2 0.3 0 0 0 2\n");
    EXPECT_NE(d.error().find("not unit length"), std::string::npos) << d.error();
    d.write("camera_poses.txt", "0.7 0.1 0.2 0.3 0 0 0 1\n");
    EXPECT_NE(d.error().find("no pose for the frame at stamp 0.5"), std::string::npos) << d.error();
  }
  {
    TempDataset d("bad_truth");
    d.write("ground_truth.csv", "stamp,id,class,x,y,z\n0.5,1,bolt,0.5,zero,0.05\n");
    EXPECT_NE(d.error().find("ground_truth.csv:2: y: expected a finite number"), std::string::npos) << d.error();
  }
  {
    TempDataset d("no_calib");
    fs::remove_all(d.dir / "calib");
    EXPECT_NE(d.error().find("calib/left.yaml"), std::string::npos) << d.error();
  }
}

}  // namespace
}  // namespace vfix::perception
