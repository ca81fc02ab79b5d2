// Broken inputs, as a careless or hostile user gives them: each ends with a non-zero exit status
// and a message naming the file or option and what would be valid, and writes no output that
// looks current.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli_runner.hpp"
#include "test_files.hpp"

namespace vfix::test {
namespace {

namespace fs = std::filesystem;

// Fails unless the command exits non-zero and says every one of `words`.
void expect_refused(const std::string& args, std::initializer_list<const char*> words) {
  const RunResult r = run_vfix(args);
  EXPECT_NE(r.status, 0) << "vfix " << args << "\n" << r.out;
  EXPECT_EQ(r.out.find("Segmentation"), std::string::npos) << r.out;
  for (const char* w : words)
    EXPECT_NE(r.out.find(w), std::string::npos) << "vfix " << args << ": no '" << w << "' in\n" << r.out;
}

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vfix_bad_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// A one-frame copy of the bundled table_a dataset (frames.csv, camera_poses.txt and the ground
// truth of its first frame only).
fs::path one_frame_dataset(const std::string& name) {
  const fs::path src = fs::path(VFIX_DATA_DIR) / "datasets" / "table_a", dst = scratch(name);
  fs::copy(src / "calib", dst / "calib");
  fs::create_directories(dst / "images");
  std::istringstream frames(read(src / "frames.csv"));
  std::string header, first;
  std::getline(frames, header);
  std::getline(frames, first);
  write(dst / "frames.csv", header + "\n" + first + "\n");
  for (const char* side : {"left", "right"})
    fs::copy(src / "images" / (std::string(side) + "_000000.jpg"),
             dst / "images" / (std::string(side) + "_000000.jpg"));
  std::istringstream poses(read(src / "camera_poses.txt"));
  std::string comment, pose;
  std::getline(poses, comment);
  std::getline(poses, pose);
  write(dst / "camera_poses.txt", comment + "\n" + pose + "\n");
  std::istringstream truth(read(src / "ground_truth.csv"));
  std::string out, line;
  std::getline(truth, line);
  out = line + "\n";
  while (std::getline(truth, line))
    if (line.rfind("0,", 0) == 0) out += line + "\n";
  write(dst / "ground_truth.csv", out);
  return dst;
}

const std::string kAloe = std::string(VFIX_OPENCV_DATA) + "/aloe";

TEST(BadInput, StereoMatcherBoundsAreNamed) {
  const std::string pair = kAloe + "L.jpg " + kAloe + "R.jpg " + kAloe + "GT.png";
  expect_refused("eval-stereo " + pair + " --num-disparities 32768", {"num_disparities 32768", "1024"});
  expect_refused("eval-stereo " + pair + " --algorithm hh --num-disparities 100000", {"num_disparities", "1024"});
  expect_refused("eval-stereo " + pair + " --block-size 999", {"block_size 999", "1..255"});
}

TEST(BadInput, EvalStereoRefusesWhatCannotBeScored) {
  const fs::path dir = scratch("eval");
  // 1x1 images and an all-zero ground truth, written by the test itself as PGM/PNG.
  write(dir / "tiny.pgm", std::string("P5\n1 1\n255\n") + char(128));
  const std::string tiny_pgm = (dir / "tiny.pgm").string();
  expect_refused("eval-stereo " + tiny_pgm + " " + tiny_pgm + " " + tiny_pgm, {"too small"});
  std::string blank = "P5\n1282 1110\n255\n";
  blank += std::string(1282 * 1110, '\0');
  write(dir / "zero.pgm", blank);
  expect_refused("eval-stereo " + kAloe + "L.jpg " + kAloe + "R.jpg " + (dir / "zero.pgm").string(),
                 {"zero.pgm", "no pixel has a ground-truth disparity"});
  std::string wide = "P5\n1282 1110\n65535\n";
  wide += std::string(1282 * 1110 * 2, '\x01');
  write(dir / "gt16.pgm", wide);
  expect_refused("eval-stereo " + kAloe + "L.jpg " + kAloe + "R.jpg " + (dir / "gt16.pgm").string(),
                 {"16-bit", "--gt-scale"});
}

TEST(BadInput, ADepthRangeThatNeedsTooManyDisparitiesIsNamed) {
  const fs::path data = one_frame_dataset("depth"), dir = scratch("depth_out");
  write(dir / "task.yaml", "perception:\n  min_depth_m: 0.001\n");
  expect_refused(
      "detect " + data.string() + " --task " + (dir / "task.yaml").string() + " --out " + (dir / "o").string(),
      {"min_depth_m", "1024"});
}

TEST(BadInput, ForceMapsOfTooManyCellsOrNoSizeAreRefused) {
  const std::string parts = std::string(VFIX_DATA_DIR) + "/demo/parts.csv";
  expect_refused("force --parts " + parts + " --map --map-half-width 1 --map-step 0.00001", {"cells a side", "401"});
  expect_refused("force --parts " + parts + " --map --map-step 1e-300", {"cells a side"});
  expect_refused("force --parts " + parts + " --map --map-step nan", {"--map-step"});
  expect_refused("force --parts " + parts + " --at 0.5,0,0.1 --holding -1", {"--holding -1", "FREE"});
}

TEST(BadInput, OutputsThatCannotBeWrittenAreErrorsAndNothingStaleRemains) {
  const fs::path data = one_frame_dataset("out"), dir = scratch("out_dir");
  fs::create_directories(dir / "parts.csv");  // a folder where the file should go
  expect_refused("detect " + data.string() + " --no-images --out " + dir.string(), {"parts.csv", "cannot write"});
  // An old result is replaced whole or not at all: never left behind by a failed run.
  const fs::path ok = scratch("out_ok");
  write(ok / "parts.csv", "stale\n");
  const RunResult r = run_vfix("detect " + data.string() + " --no-images --out " + ok.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(read(ok / "parts.csv").rfind("stamp,track_id,class,x,y,z\n", 0), 0u);
  for (const auto& e : fs::directory_iterator(ok))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
}

TEST(BadInput, LiveConfigurationsWithImpossibleValuesAreRefused) {
  const fs::path dir = scratch("live");
  const std::string base = read(fs::path(VFIX_DATA_DIR) / "live" / "dry_run.yaml");
  auto variant = [&](const std::string& from, const std::string& to) {
    std::string text = base;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    // Relative paths stay relative to the bundled file's folder.
    text = std::regex_replace(text, std::regex("\\.\\./"), std::string(VFIX_DATA_DIR) + "/live/../");
    const fs::path p = dir / "live.yaml";
    write(p, text);
    return p.string();
  };
  const std::string out = " --out " + (dir / "o").string();
  expect_refused("teleop --config " + variant("{driver: sim-krc, cycle_ms: 5}", "{driver: fri, port: 70000}") + out,
                 {"devices.arm.port", "1..65535"});
  expect_refused(
      "teleop --config " + variant("{driver: sim-netft}", "{driver: netft, host: 127.0.0.1, port: -1}") + out,
      {"devices.wrist.port"});
  expect_refused("teleop --config " + variant("{driver: sim-robotiq}", "{driver: robotiq, host: gripper.local}") + out,
                 {"devices.gripper.host", "IPv4"});
  expect_refused("teleop --config " + variant("duration_s: 5", "duration_s: 5\nperception: {source: webcam}") + out,
                 {"perception.source", "'webcam' is not one of: cameras, ros"});
  // Over ROS the parts come from a topic: cameras of the session's own would be a contradiction.
  expect_refused("teleop --config " + variant("duration_s: 5", "duration_s: 5\nperception: {source: ros}") + out,
                 {"calibration", "not used with perception.source ros"});
  expect_refused("teleop --config " +
                     variant("duration_s: 5", "duration_s: 5\nperception: {source: cameras, topic: /vfix/parts}") + out,
                 {"perception", "apply to source: ros"});
  const std::string dry = (fs::path(VFIX_DATA_DIR) / "live" / "dry_run.yaml").string();
  expect_refused("teleop --config " + dry + " --duration -1" + out, {"--duration"});
  expect_refused("teleop --config " + dry + " --duration nan" + out, {"--duration", "finite"});
}

TEST(BadInput, SimulatedSessionOnRosOptionsThatContradictEachOtherAreRefused) {
  const std::string out = " --out " + scratch("sim_ros").string();
  expect_refused("teleop --sim --perception ros" + out, {"--perception ros needs --ros"});
  expect_refused("teleop --sim --ros --no-fixtures" + out, {"--ros needs the fixtures"});
  expect_refused("teleop --sim --ros --trials 2" + out, {"--ros runs single trials"});
  expect_refused("teleop --sim --ros --perception camera" + out, {"--perception", "own", "ros"});
  expect_refused("teleop --sim --ros --ros-wait 0" + out, {"--ros-wait"});
}

TEST(BadInput, CalibrationsThatAreNoStereoRigAreRefused) {
  const fs::path dir = scratch("calib");
  const std::string d = VFIX_OPENCV_DATA;
  std::string swapped = "left,right\n", same = "left,right\n", repeated = "left,right\n";
  for (int i : {1, 2, 3, 4, 5, 6}) {
    char l[64], r[64];
    std::snprintf(l, sizeof l, "%s/left%02d.jpg", d.c_str(), i);
    std::snprintf(r, sizeof r, "%s/right%02d.jpg", d.c_str(), i);
    swapped += std::string(r) + "," + l + "\n";
    same += std::string(l) + "," + l + "\n";
    repeated += std::string(l) + "," + r + "\n";
  }
  repeated += d + "/left01.jpg," + d + "/right01.jpg\n";
  write(dir / "swapped.csv", swapped);
  write(dir / "same.csv", same);
  write(dir / "repeated.csv", repeated);
  expect_refused("calibrate --pairs " + (dir / "swapped.csv").string() + " --out " + (dir / "s").string(), {"swapped"});
  EXPECT_FALSE(fs::exists(dir / "s" / "left.yaml")) << "a refused calibration is not written";
  expect_refused("calibrate --pairs " + (dir / "same.csv").string() + " --out " + (dir / "o").string(),
                 {"same.csv:2", "same image"});
  expect_refused("calibrate --pairs " + (dir / "repeated.csv").string() + " --out " + (dir / "o").string(),
                 {"repeated.csv:8", "repeats"});
  expect_refused(
      "calibrate --pairs " + (dir / "repeated.csv").string() + " --square 1e300 --out " + (dir / "o").string(),
      {"--square", "0.001..1"});
}

TEST(BadInput, ACalibrationWithAWildDistortionIsNamed) {
  const fs::path data = one_frame_dataset("k1");
  std::string left = read(data / "calib" / "left.yaml");
  const std::regex coefficients("(distortion_coefficients:[^\\[]*\\[)[^,\\]]*");
  left = std::regex_replace(left, coefficients, "$011e308");
  write(data / "calib" / "left.yaml", left);
  expect_refused("detect " + data.string() + " --no-images --out " + scratch("k1_out").string(),
                 {"left.yaml", "distortion_coefficients[0]"});
}

TEST(BadInput, BrokenImagesAreNamedAndGreyImagesCannotShowAColourMark) {
  const fs::path data = one_frame_dataset("jpeg");
  const std::string jpeg = read(data / "images" / "left_000000.jpg");
  write(data / "images" / "left_000000.jpg", jpeg.substr(0, jpeg.size() / 2));
  expect_refused("detect " + data.string() + " --no-images --out " + scratch("jpeg_out").string(),
                 {"left_000000.jpg", "truncated"});
  const fs::path grey = one_frame_dataset("grey");
  for (const char* side : {"left", "right"}) {
    const fs::path p = grey / "images" / (std::string(side) + "_000000.jpg");
    cv::Mat image = cv::imread(p.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(image.empty());
    cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
    ASSERT_TRUE(cv::imwrite(p.string(), image));
  }
  expect_refused("detect " + grey.string() + " --no-images --out " + scratch("grey_out").string(),
                 {"left_000000.jpg", "grey", "fixture"});
}

TEST(BadInput, GroundTruthForFramesTheDatasetDoesNotListIsAnError) {
  const fs::path data = one_frame_dataset("gt");
  std::string truth = read(data / "ground_truth.csv");
  truth += "0.7,1,bolt,0.45,0.06,0.11\n";
  write(data / "ground_truth.csv", truth);
  expect_refused("detect " + data.string() + " --evaluate --no-images --out " + scratch("gt_out").string(),
                 {"ground_truth.csv", "0.7", "frames.csv"});
}

TEST(BadInput, TaskFilesThatAreNotYamlOrMisspellTheirSectionsAreRefused) {
  const fs::path dir = scratch("task");
  const std::string parts = std::string(VFIX_DATA_DIR) + "/demo/parts.csv";
  write(dir / "binary.yaml", std::string("\x7f"
                                         "ELF\x02\x01\x01\0\0\0\0\xff\xfe",
                                         13));
  expect_refused("force --parts " + parts + " --at 0.5,0,0.1 --task " + (dir / "binary.yaml").string(),
                 {"binary.yaml"});
  write(dir / "typo.yaml", "fixture:\n  saturation_N: 5\n");
  expect_refused("force --parts " + parts + " --at 0.5,0,0.1 --task " + (dir / "typo.yaml").string(),
                 {"typo.yaml", "fixture", "fixtures"});
  write(dir / "twice.yaml", "fixtures:\n  saturation_N: 5\n  saturation_N: 7\n");
  expect_refused("force --parts " + parts + " --at 0.5,0,0.1 --task " + (dir / "twice.yaml").string(),
                 {"twice.yaml:3", "saturation_N", "twice"});
}

}  // namespace
}  // namespace vfix::test
