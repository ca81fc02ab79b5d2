#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "test_files.hpp"
#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::perception {
namespace {

StereoCalibration example() {
  StereoCalibration s;
  for (CameraInfo* c : {&s.left, &s.right}) {
    c->image_size = cv::Size(1292, 964);
    c->K = cv::Matx33d(1100, 0, 640, 0, 1100, 480, 0, 0, 1);
    c->D = {-0.1, 0.05, 0.001, -0.002, 0.0};
    c->R = cv::Matx33d::eye();
    c->P = cv::Matx34d(1050, 0, 646, 0, 0, 1050, 482, 0, 0, 0, 1, 0);
  }
  s.left.camera_name = "left";
  s.right.camera_name = "right";
  s.right.P(0, 3) = -1050 * 0.06;  // 6 cm baseline
  return s;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(StereoCalibration, RosCameraInfoRoundTrip) {
  const StereoCalibration s = example();
  const std::string l = test::write_temp_file("left.yaml", ""), r = test::write_temp_file("right.yaml", "");
  write_ros_camera_info(s.left, l);
  write_ros_camera_info(s.right, r);
  const StereoCalibration back = load_ros_stereo(l, r);
  EXPECT_EQ(back.left.image_size, cv::Size(1292, 964));
  EXPECT_LT(cv::norm(back.left.K - s.left.K), 1e-9);
  EXPECT_LT(cv::norm(back.right.P - s.right.P), 1e-9);
  EXPECT_EQ(back.left.D, s.left.D);
  EXPECT_NEAR(back.baseline_m(), 0.06, 1e-12);
  EXPECT_NEAR(back.focal_px(), 1050, 1e-12);
  EXPECT_FALSE(back.already_rectified());
}

TEST(StereoCalibration, QReprojectsDisparityToDepth) {
  const cv::Matx44d Q = example().Q();
  // A point 0.5 m ahead: disparity f * B / Z = 1050 * 0.06 / 0.5 = 126 px.
  const cv::Vec4d h = Q * cv::Vec4d(700, 500, 126, 1);
  EXPECT_NEAR(h[2] / h[3], 0.5, 1e-9);
  EXPECT_NEAR(h[0] / h[3], (700 - 646) * 0.5 / 1050, 1e-9);
}

TEST(StereoCalibration, AlreadyRectifiedWhenNothingToUndo) {
  StereoCalibration s = example();
  for (CameraInfo* c : {&s.left, &s.right}) {
    c->D.assign(5, 0.0);
    c->K = cv::Matx33d(1050, 0, 646, 0, 1050, 482, 0, 0, 1);
  }
  EXPECT_TRUE(s.already_rectified());
}

TEST(StereoCalibration, OpenCvFilesRoundTrip) {
  StereoCalibration s = example();
  s.R_right_left = cv::Matx33d::eye();
  s.T_right_left_m = cv::Vec3d(-0.06, 0, 0);
  const std::string i = test::write_temp_file("intrinsics.yml", ""), e = test::write_temp_file("extrinsics.yml", "");
  write_opencv_stereo(s, i, e);
  const StereoCalibration back = load_opencv_stereo(i, e);
  EXPECT_EQ(back.left.image_size, cv::Size(1292, 964));
  EXPECT_LT(cv::norm(back.right.K - s.right.K), 1e-9);
  EXPECT_NEAR(back.baseline_m(), 0.06, 1e-12);
  ASSERT_TRUE(back.T_right_left_m.has_value());
  EXPECT_NEAR((*back.T_right_left_m)[0], -0.06, 1e-12);
}

TEST(StereoCalibration, ErrorsNameTheFileAndField) {
  const StereoCalibration s = example();
  const std::string l = test::write_temp_file("l.yaml", ""), r = test::write_temp_file("r.yaml", "");
  write_ros_camera_info(s.left, l);
  write_ros_camera_info(s.right, r);
  std::string e = error_of([&] { load_ros_stereo(l, "/nonexistent/right.yaml"); });
  EXPECT_NE(e.find("/nonexistent/right.yaml"), std::string::npos) << e;
  const std::string no_p =
      test::write_temp_file("no_p.yaml",
                            "image_width: 10\nimage_height: 10\ncamera_name: x\ndistortion_model: plumb_bob\n"
                            "camera_matrix: {rows: 3, cols: 3, data: [1, 0, 5, 0, 1, 5, 0, 0, 1]}\n"
                            "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n"
                            "rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n");
  e = error_of([&] { load_ros_stereo(no_p, r); });
  EXPECT_NE(e.find("no_p.yaml: projection_matrix: missing"), std::string::npos) << e;
  const std::string bad_k = test::write_temp_file("bad_k.yaml",
                                                  "image_width: 10\nimage_height: 10\ndistortion_model: plumb_bob\n"
                                                  "camera_matrix: {rows: 3, cols: 3, data: [1, 0, 5]}\n");
  e = error_of([&] { load_ros_stereo(bad_k, r); });
  EXPECT_NE(e.find("camera_matrix: expected 3x3"), std::string::npos) << e;
  const std::string bad_model =
      test::write_temp_file("model.yaml", "image_width: 10\nimage_height: 10\ndistortion_model: fisheye\n");
  e = error_of([&] { load_ros_stereo(bad_model, r); });
  EXPECT_NE(e.find("distortion_model: expected plumb_bob or rational_polynomial"), std::string::npos) << e;
  StereoCalibration flipped = s;
  flipped.right.P(0, 3) = 1050 * 0.06;
  write_ros_camera_info(flipped.right, r);
  e = error_of([&] { load_ros_stereo(l, r); });
  EXPECT_NE(e.find("Tx must be negative"), std::string::npos) << e;
  const auto empty_dir = std::filesystem::temp_directory_path() / "vfix_empty_dataset";
  std::filesystem::create_directories(empty_dir);
  e = error_of([&] { load_dataset_calibration(empty_dir.string()); });
  EXPECT_NE(e.find("calib/left.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("calib/intrinsics.yml"), std::string::npos) << e;
}

}  // namespace
}  // namespace vfix::perception
