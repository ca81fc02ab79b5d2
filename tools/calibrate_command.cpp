// vfix calibrate: a stereo pair's calibration from chessboard image pairs.
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/perception/chessboard_calibration.hpp"

namespace vfix::tools {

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
  cmd->add_option("--square", o->square_m, "Square size [m]")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "Output folder")->required();
  return [o]() {
    int cols = 0, rows = 0;
    char tail = 0;
    if (std::sscanf(o->board.c_str(), "%dx%d%c", &cols, &rows, &tail) != 2 || cols < 2 || rows < 2) {
      throw std::runtime_error("calibrate: --board " + o->board + ": expected COLSxROWS, e.g. 9x6");
    }
    const auto pairs = perception::read_pairs_csv(o->pairs);
    std::cerr << "calibrate: " << pairs.size() << " pairs, board " << cols << "x" << rows << ", square " << o->square_m
              << " m\n";
    const perception::StereoCalibrationReport r =
        perception::calibrate_stereo(pairs, cv::Size(cols, rows), o->square_m);
    for (const auto& why : r.rejected) std::cerr << "calibrate: skipped " << why << '\n';
    std::filesystem::create_directories(o->out);
    const std::filesystem::path out(o->out);
    perception::write_ros_camera_info(r.calibration.left, (out / "left.yaml").string());
    perception::write_ros_camera_info(r.calibration.right, (out / "right.yaml").string());
    perception::write_opencv_stereo(r.calibration, (out / "intrinsics.yml").string(),
                                    (out / "extrinsics.yml").string());
    std::cerr << "calibrate: " << r.pairs_used << " pairs used; baseline " << r.calibration.baseline_m()
              << " m, written to " << o->out << '\n';
    std::printf("rms_px: %.4f\nepipolar_px: %.4f\n", r.rms_px, r.epipolar_px);
    return 0;
  };
}

}  // namespace vfix::tools
