// vfix calibrate: a stereo pair's calibration from chessboard image pairs.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/perception/chessboard_calibration.hpp"

namespace vfix::tools {

// A stereo calibration with more reprojection error than this is not a calibration.
constexpr double kMaxRmsPx = 2.0;

std::function<int()> add_calibrate_command(CLI::App& app) {
  struct Options {
    std::string pairs, out, board = "9x6";
    double square_m = 0.025;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("calibrate", "Calibrate a stereo pair from chessboard image pairs");
  cmd->footer(
      "Writes DIR/left.yaml and DIR/right.yaml (ROS camera_info) and DIR/intrinsics.yml, DIR/extrinsics.yml\n"
      "(OpenCV stereo_calib format); prints rms_px and epipolar_px (average epipolar error) on their own lines.");
  cmd->add_option("--pairs", o->pairs, "CSV with header left,right (paths relative to the file, or absolute)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--board", o->board, "Inner corners, COLSxROWS")->capture_default_str();
  cmd->add_option("--square", o->square_m, "Square size [m], 0.001..1")->capture_default_str();
  cmd->add_option("--out", o->out, "Output folder")->required();
  return [o]() {
    int cols = 0, rows = 0;
    char tail = 0;
    if (std::sscanf(o->board.c_str(), "%dx%d%c", &cols, &rows, &tail) != 2 || cols < 2 || rows < 2) {
      throw std::runtime_error("calibrate: --board " + o->board + ": expected COLSxROWS, e.g. 9x6");
    }
    if (!(o->square_m >= 0.001 && o->square_m <= 1.0)) {
      throw std::runtime_error("calibrate: --square " + std::to_string(o->square_m) +
                               ": a chessboard square is 0.001..1 m");
    }
    const auto pairs = perception::read_pairs_csv(o->pairs);
    std::cerr << "calibrate: " << pairs.size() << " pairs, board " << cols << "x" << rows << ", square " << o->square_m
              << " m\n";
    const perception::StereoCalibrationReport r =
        perception::calibrate_stereo(pairs, cv::Size(cols, rows), o->square_m);
    for (const auto& why : r.rejected) std::cerr << "calibrate: skipped " << why << '\n';
    // What a reader would refuse is not written: a swapped pair, one camera twice, a wild fit.
    r.calibration.validate("calibrate: the calibration of " + o->pairs);
    if (!(r.rms_px < kMaxRmsPx)) {
      throw std::runtime_error("calibrate: reprojection rms " + std::to_string(r.rms_px) + " px of " + o->pairs +
                               " exceeds " + std::to_string(kMaxRmsPx) +
                               " px: wrong --board or --square, or mismatched pairs");
    }
    std::filesystem::create_directories(o->out);
    const std::filesystem::path out(o->out);
    for (const auto& [name, info] :
         {std::pair<const char*, const perception::CameraInfo*>{"left.yaml", &r.calibration.left},
          std::pair<const char*, const perception::CameraInfo*>{"right.yaml", &r.calibration.right}}) {
      core::write_file_whole((out / name).string(),
                             [&](const std::string& tmp) { perception::write_ros_camera_info(*info, tmp); });
    }
    core::write_file_whole((out / "intrinsics.yml").string(), [&](const std::string& intrinsics_tmp) {
      core::write_file_whole((out / "extrinsics.yml").string(), [&](const std::string& extrinsics_tmp) {
        perception::write_opencv_stereo(r.calibration, intrinsics_tmp, extrinsics_tmp);
      });
    });
    std::cerr << "calibrate: " << r.pairs_used << " pairs used; baseline " << r.calibration.baseline_m()
              << " m, written to " << o->out << '\n';
    std::printf("rms_px: %.4f\nepipolar_px: %.4f\n", r.rms_px, r.epipolar_px);
    return 0;
  };
}

}  // namespace vfix::tools
