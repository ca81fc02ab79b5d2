#include "vfix/perception/chessboard_calibration.hpp"

#include "vfix/perception/dataset.hpp"

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace vfix::perception {

std::vector<ChessboardPair> read_pairs_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open the pairs file");
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  auto trim = [](std::string s) {
    const auto b = s.find_first_not_of(" \t\r"), e = s.find_last_not_of(" \t\r");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
  };
  auto resolve = [&](const std::string& p) {
    const std::filesystem::path fp(trim(p));
    return (fp.is_absolute() ? fp : base / fp).string();
  };
  std::string line;
  if (!std::getline(in, line) || trim(line) != "left,right") {
    throw std::runtime_error(path + ":1: expected the header left,right");
  }
  std::vector<ChessboardPair> pairs;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto comma = line.find(',');
    if (comma == std::string::npos || line.find(',', comma + 1) != std::string::npos) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected two paths, left,right");
    }
    ChessboardPair pair{resolve(line.substr(0, comma)), resolve(line.substr(comma + 1))};
    const std::string at = path + ":" + std::to_string(line_no) + ": ";
    if (std::filesystem::path(pair.left_path).lexically_normal() ==
        std::filesystem::path(pair.right_path).lexically_normal())
      throw std::runtime_error(at + "left and right name the same image " + pair.left_path);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      if (pairs[i].left_path == pair.left_path || pairs[i].right_path == pair.right_path ||
          pairs[i].left_path == pair.right_path || pairs[i].right_path == pair.left_path) {
        throw std::runtime_error(at + "repeats an image of pair " + std::to_string(i + 1) +
                                 " (each view of the board once)");
      }
    }
    pairs.push_back(std::move(pair));
  }
  if (pairs.empty()) throw std::runtime_error(path + ": no image pairs after the header");
  return pairs;
}

double average_epipolar_error(const std::vector<std::vector<cv::Point2f>>& left_points,
                              const std::vector<std::vector<cv::Point2f>>& right_points, const cv::Matx33d& K1,
                              const std::vector<double>& D1, const cv::Matx33d& K2, const std::vector<double>& D2,
                              const cv::Matx33d& F) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < left_points.size(); ++i) {
    std::vector<cv::Point2f> ul, ur;
    cv::undistortPoints(left_points[i], ul, K1, D1, cv::noArray(), K1);
    cv::undistortPoints(right_points[i], ur, K2, D2, cv::noArray(), K2);
    std::vector<cv::Vec3f> lines_in_right, lines_in_left;
    cv::computeCorrespondEpilines(ul, 1, F, lines_in_right);
    cv::computeCorrespondEpilines(ur, 2, F, lines_in_left);
    for (std::size_t j = 0; j < ul.size(); ++j) {
      sum += std::abs(ul[j].x * lines_in_left[j][0] + ul[j].y * lines_in_left[j][1] + lines_in_left[j][2]) +
             std::abs(ur[j].x * lines_in_right[j][0] + ur[j].y * lines_in_right[j][1] + lines_in_right[j][2]);
    }
    n += ul.size();
  }
  return n ? sum / static_cast<double>(n) : 0.0;
}

StereoCalibrationReport calibrate_stereo(const std::vector<ChessboardPair>& pairs, cv::Size board, double square_m) {
  if (board.width < 2 || board.height < 2)
    throw std::runtime_error("calibrate: the board needs at least 2x2 inner corners");
  if (!(square_m > 0)) throw std::runtime_error("calibrate: the square size must be > 0");
  StereoCalibrationReport report;
  std::vector<std::vector<cv::Point2f>> points[2];
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<cv::Point3f> board_points;
  for (int y = 0; y < board.height; ++y)
    for (int x = 0; x < board.width; ++x) board_points.emplace_back(x * square_m, y * square_m, 0.0f);
  cv::Size size;
  const cv::TermCriteria subpix(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01);
  for (const ChessboardPair& pair : pairs) {
    cv::Mat images[2] = {read_image(pair.left_path, cv::IMREAD_GRAYSCALE),
                         read_image(pair.right_path, cv::IMREAD_GRAYSCALE)};
    std::vector<cv::Point2f> corners[2];
    bool found = true;
    for (int s = 0; s < 2; ++s) {
      const std::string& path = s == 0 ? pair.left_path : pair.right_path;
      if (images[s].empty()) throw std::runtime_error(path + ": cannot read the image");
      if (size.empty()) size = images[s].size();
      if (images[s].size() != size) throw std::runtime_error(path + ": image size differs from the first image's");
      found = found && cv::findChessboardCorners(images[s], board, corners[s],
                                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (found) cv::cornerSubPix(images[s], corners[s], cv::Size(11, 11), cv::Size(-1, -1), subpix);
    }
    if (!found) {
      report.rejected.push_back(pair.left_path + " / " + pair.right_path + ": board not found in both images");
      continue;
    }
    points[0].push_back(corners[0]);
    points[1].push_back(corners[1]);
    object.push_back(board_points);
  }
  report.pairs_used = static_cast<int>(object.size());
  if (report.pairs_used < 3) {
    throw std::runtime_error("calibrate: the board was found in both images of only " +
                             std::to_string(report.pairs_used) + " pairs; at least 3 are needed");
  }
  // Each camera alone first (plumb_bob), then the pair from those intrinsics.
  cv::Mat K[2], D[2];
  for (int s = 0; s < 2; ++s) {
    std::vector<cv::Mat> rvecs, tvecs;
    cv::calibrateCamera(object, points[s], size, K[s], D[s], rvecs, tvecs);
  }
  cv::Mat R, T, E, F;
  report.rms_px = cv::stereoCalibrate(object, points[0], points[1], K[0], D[0], K[1], D[1], size, R, T, E, F,
                                      cv::CALIB_USE_INTRINSIC_GUESS,
                                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-5));
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K[0], D[0], K[1], D[1], size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0);

  StereoCalibration& c = report.calibration;
  auto fill = [&](CameraInfo* info, const char* name, const cv::Mat& k, const cv::Mat& d, const cv::Mat& r,
                  const cv::Mat& p) {
    info->camera_name = name;
    info->image_size = size;
    info->K = cv::Matx33d(k);
    info->distortion_model = "plumb_bob";
    info->D.assign(d.begin<double>(), d.end<double>());
    info->R = cv::Matx33d(r);
    info->P = cv::Matx34d(p);
  };
  fill(&c.left, "left", K[0], D[0], R1, P1);
  fill(&c.right, "right", K[1], D[1], R2, P2);
  c.R_right_left = cv::Matx33d(R);
  c.T_right_left_m = cv::Vec3d(T.at<double>(0), T.at<double>(1), T.at<double>(2));
  report.epipolar_px =
      average_epipolar_error(points[0], points[1], c.left.K, c.left.D, c.right.K, c.right.D, cv::Matx33d(F));
  return report;
}

}  // namespace vfix::perception
