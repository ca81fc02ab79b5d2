#pragma once
// Stereo calibration from chessboard image pairs.

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "vfix/perception/stereo_calibration.hpp"

namespace vfix::perception {

struct ChessboardPair {
  std::string left_path, right_path;
};

struct StereoCalibrationReport {
  StereoCalibration calibration;
  double rms_px = 0;       ///< Reprojection RMS of cv::stereoCalibrate over both cameras.
  double epipolar_px = 0;  ///< Average distance of each corner to its epipolar line.
  int pairs_used = 0;
  std::vector<std::string> rejected;  ///< Pairs where the board was not found, with the reason.
};

/// Corners with sub-pixel refinement, each camera calibrated alone (plumb_bob, 5 coefficients),
/// then cv::stereoCalibrate from those, then cv::stereoRectify (alpha 0). `board` counts inner
/// corners; square_m is the square size [m]. Throws std::runtime_error naming the image that
/// cannot be read, or when fewer than 3 pairs show the board.
StereoCalibrationReport calibrate_stereo(const std::vector<ChessboardPair>& pairs, cv::Size board, double square_m);

/// Reads PAIRS.csv: header `left,right`, paths relative to the file's folder or absolute.
std::vector<ChessboardPair> read_pairs_csv(const std::string& path);

/// Average epipolar error [px] of matched points of a calibrated pair (the stereo_calib sample's check).
double average_epipolar_error(const std::vector<std::vector<cv::Point2f>>& left_points,
                              const std::vector<std::vector<cv::Point2f>>& right_points, const cv::Matx33d& K1,
                              const std::vector<double>& D1, const cv::Matx33d& K2, const std::vector<double>& D2,
                              const cv::Matx33d& F);

}  // namespace vfix::perception
