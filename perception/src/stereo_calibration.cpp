#include "vfix/perception/stereo_calibration.hpp"

#include "vfix/core/yaml_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core/persistence.hpp>
#include <regex>
#include <stdexcept>
#include <tuple>

namespace vfix::perception {
namespace {

bool finite(const cv::Mat& m) { return cv::checkRange(m); }

[[noreturn]] void fail(const std::string& source, const std::string& field, const std::string& msg) {
  throw std::runtime_error(source + ": " + field + ": " + msg);
}

// A ROS camera_info matrix entry: {rows: R, cols: C, data: [...]}.
std::vector<double> read_matrix(const YAML::Node& root, const std::string& source, const char* field, int rows,
                                int cols_min, int cols_max) {
  const YAML::Node n = root[field];
  if (!n) fail(source, field, "missing (expected {rows, cols, data})");
  std::vector<double> data;
  int r = 0, c = 0;
  try {
    r = n["rows"].as<int>();
    c = n["cols"].as<int>();
    data = n["data"].as<std::vector<double>>();
  } catch (const YAML::Exception&) {
    fail(source, field, "expected {rows: int, cols: int, data: [numbers]}");
  }
  if (r != rows || c < cols_min || c > cols_max || static_cast<int>(data.size()) != r * c) {
    fail(source, field,
         "expected " + std::to_string(rows) + "x" + std::to_string(cols_min) +
             (cols_min != cols_max ? ".." + std::to_string(cols_max) : "") + " with rows*cols values, got " +
             std::to_string(r) + "x" + std::to_string(c) + " with " + std::to_string(data.size()));
  }
  for (double v : data) {
    if (!std::isfinite(v)) fail(source, field, "holds a non-finite value");
  }
  return data;
}

CameraInfo read_camera_info(const std::string& path) {
  if (!std::filesystem::exists(path)) throw std::runtime_error(path + ": no such calibration file");
  const YAML::Node root = core::parse_yaml_strictly(
      core::read_text_file(path), path,
      {"image_width", "image_height", "camera_name", "camera_matrix", "distortion_model", "distortion_coefficients",
       "rectification_matrix", "projection_matrix", "binning_x", "binning_y", "roi"});
  if (!root.IsMap()) fail(path, "(top level)", "expected a camera_info mapping");
  CameraInfo c;
  try {
    if (!root["image_width"] || !root["image_height"]) fail(path, "image_width/image_height", "missing");
    c.image_size = cv::Size(root["image_width"].as<int>(), root["image_height"].as<int>());
    c.camera_name = root["camera_name"] ? root["camera_name"].as<std::string>() : "";
    c.distortion_model = root["distortion_model"] ? root["distortion_model"].as<std::string>() : "";
  } catch (const YAML::Exception&) {
    fail(path, "image_width/image_height/camera_name/distortion_model", "expected integers and strings");
  }
  if (c.image_size.width <= 0 || c.image_size.height <= 0) fail(path, "image_width/image_height", "must be > 0");
  if (c.distortion_model != "plumb_bob" && c.distortion_model != "rational_polynomial") {
    fail(path, "distortion_model", "expected plumb_bob or rational_polynomial, got '" + c.distortion_model + "'");
  }
  const auto K = read_matrix(root, path, "camera_matrix", 3, 3, 3);
  const int nd = c.distortion_model == "plumb_bob" ? 5 : 8;
  c.D = read_matrix(root, path, "distortion_coefficients", 1, nd, nd);
  const auto R = read_matrix(root, path, "rectification_matrix", 3, 3, 3);
  const auto P = read_matrix(root, path, "projection_matrix", 3, 4, 4);
  for (int i = 0; i < 9; ++i) {
    c.K.val[i] = K[i];
    c.R.val[i] = R[i];
  }
  for (int i = 0; i < 12; ++i) c.P.val[i] = P[i];
  return c;
}

void emit_matrix(YAML::Emitter& out, const char* key, const double* data, int rows, int cols) {
  out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << rows << YAML::Key << "cols" << YAML::Value << cols;
  out << YAML::Key << "data" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < rows * cols; ++i) out << data[i];
  out << YAML::EndSeq << YAML::EndMap;
}

template <class M>
M read_cv(const cv::FileStorage& fs, const std::string& source, const char* name) {
  cv::Mat m;
  fs[name] >> m;
  if (m.empty()) fail(source, name, "missing");
  m.convertTo(m, CV_64F);
  if (m.rows != M::rows || m.cols * m.channels() != M::cols) {
    fail(source, name,
         "expected " + std::to_string(M::rows) + "x" + std::to_string(M::cols) + ", got " + std::to_string(m.rows) +
             "x" + std::to_string(m.cols));
  }
  if (!finite(m)) fail(source, name, "holds a non-finite value");
  M out;
  for (int r = 0; r < M::rows; ++r)
    for (int c = 0; c < M::cols; ++c) out(r, c) = m.at<double>(r, c);
  return out;
}

std::vector<double> read_distortion(const cv::FileStorage& fs, const std::string& source, const char* name) {
  cv::Mat m;
  fs[name] >> m;
  if (m.empty()) fail(source, name, "missing");
  m.convertTo(m, CV_64F);
  const int n = static_cast<int>(m.total());
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) fail(source, name, "expected 4, 5, 8, 12 or 14 coefficients");
  if (!finite(m)) fail(source, name, "holds a non-finite value");
  return std::vector<double>(m.begin<double>(), m.end<double>());
}

}  // namespace

cv::Matx44d StereoCalibration::Q() const {
  const double f = left.P(0, 0), cx = left.P(0, 2), cy = left.P(1, 2), cx_r = right.P(0, 2);
  const double tx = right.P(0, 3) / right.P(0, 0);  // -baseline [m]
  return cv::Matx44d(1, 0, 0, -cx, 0, 1, 0, -cy, 0, 0, 0, f, 0, 0, -1.0 / tx, (cx - cx_r) / tx);
}

bool StereoCalibration::already_rectified() const {
  auto plain = [](const CameraInfo& c) {
    for (double d : c.D)
      if (d != 0.0) return false;
    if (cv::norm(c.R - cv::Matx33d::eye()) > 1e-12) return false;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k)
        if (std::abs(c.P(r, k) - c.K(r, k)) > 1e-9) return false;
    return true;
  };
  return plain(left) && plain(right);
}

void StereoCalibration::validate(const std::string& source) const {
  if (left.image_size != right.image_size) {
    throw std::invalid_argument(source + ": left and right image sizes differ");
  }
  if (left.image_size.width < 8 || left.image_size.height < 8) {
    throw std::invalid_argument(source + ": image size " + std::to_string(left.image_size.width) + "x" +
                                std::to_string(left.image_size.height) + " is not a camera's");
  }
  for (const CameraInfo* c : {&left, &right}) {
    const std::string which = c == &left ? "left" : "right";
    auto finite = [](const auto& m) {
      for (int i = 0; i < m.rows * m.cols; ++i)
        if (!std::isfinite(m.val[i])) return false;
      return true;
    };
    if (!finite(c->K) || !finite(c->R) || !finite(c->P))
      throw std::invalid_argument(source + ": " + which + " camera_matrix, rectification or projection is not finite");
    for (std::size_t i = 0; i < c->D.size(); ++i) {
      if (!(std::abs(c->D[i]) < kMaxDistortionCoefficient)) {
        char value[32];
        std::snprintf(value, sizeof value, "%g", c->D[i]);
        throw std::invalid_argument(source + ": " + which + " distortion_coefficients[" + std::to_string(i) +
                                    "] = " + value + " is not a lens's (|D| < " +
                                    std::to_string(static_cast<int>(kMaxDistortionCoefficient)) + ")");
      }
    }
    const double w = c->image_size.width, h = c->image_size.height;
    for (const auto& [cx, cy, what] :
         {std::tuple<double, double, const char*>{c->K(0, 2), c->K(1, 2), "camera_matrix"},
          std::tuple<double, double, const char*>{c->P(0, 2), c->P(1, 2), "projection_matrix"}}) {
      if (!(cx >= 0 && cx < w && cy >= 0 && cy < h)) {
        throw std::invalid_argument(source + ": " + which + " " + what + " principal point (" + std::to_string(cx) +
                                    ", " + std::to_string(cy) + ") lies outside the " +
                                    std::to_string(c->image_size.width) + "x" + std::to_string(c->image_size.height) +
                                    " image");
      }
    }
    const cv::Matx33d RtR = c->R.t() * c->R;
    if (cv::norm(RtR - cv::Matx33d::eye()) > 1e-4 || cv::determinant(c->R) < 0) {
      throw std::invalid_argument(source + ": " + which + " rectification_matrix is not a rotation");
    }
  }
  for (const CameraInfo* c : {&left, &right}) {
    const std::string which = c == &left ? "left" : "right";
    if (!(c->K(0, 0) > 0 && c->K(1, 1) > 0 && c->P(0, 0) > 0 && c->P(1, 1) > 0)) {
      throw std::invalid_argument(source + ": " + which + " focal lengths must be > 0");
    }
  }
  if (std::abs(left.P(0, 0) - right.P(0, 0)) > 1e-6 * left.P(0, 0) || std::abs(left.P(1, 2) - right.P(1, 2)) > 1e-6) {
    throw std::invalid_argument(source +
                                ": left and right projection matrices are not a rectified pair (fx, cy differ)");
  }
  if (!(baseline_m() > 0.0)) {
    throw std::invalid_argument(source + ": right projection_matrix Tx must be negative (Tx = -fx * baseline), got " +
                                std::to_string(right.P(0, 3)) + " (are left and right swapped?)");
  }
  if (!(baseline_m() >= kMinBaselineM && baseline_m() <= kMaxBaselineM)) {
    throw std::invalid_argument(source + ": baseline " + std::to_string(baseline_m()) + " m is not a stereo rig's (" +
                                std::to_string(kMinBaselineM) + ".." + std::to_string(kMaxBaselineM) +
                                " m; the same camera twice?)");
  }
}

StereoCalibration load_ros_stereo(const std::string& left_yaml, const std::string& right_yaml) {
  StereoCalibration s;
  s.left = read_camera_info(left_yaml);
  s.right = read_camera_info(right_yaml);
  try {
    s.validate(left_yaml + " + " + right_yaml);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  return s;
}

void write_ros_camera_info(const CameraInfo& c, const std::string& path) {
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << c.image_size.width;
  out << YAML::Key << "image_height" << YAML::Value << c.image_size.height;
  out << YAML::Key << "camera_name" << YAML::Value << c.camera_name;
  emit_matrix(out, "camera_matrix", c.K.val, 3, 3);
  out << YAML::Key << "distortion_model" << YAML::Value << c.distortion_model;
  emit_matrix(out, "distortion_coefficients", c.D.data(), 1, static_cast<int>(c.D.size()));
  emit_matrix(out, "rectification_matrix", c.R.val, 3, 3);
  emit_matrix(out, "projection_matrix", c.P.val, 3, 4);
  out << YAML::EndMap;
  std::ofstream file(path);
  file << out.c_str() << '\n';
  if (!file) throw std::runtime_error(path + ": cannot write");
}

void check_opencv_calibration_file(const std::string& path) {
  constexpr std::uintmax_t kMaxCalibrationFileBytes = 1 << 20;
  if (std::filesystem::file_size(path) > kMaxCalibrationFileBytes)
    throw std::runtime_error(path + ": " + std::to_string(std::filesystem::file_size(path)) +
                             " bytes is no calibration file (at most 1 MiB)");
  const std::string text = core::read_text_file(path);
  // YAML "rows: 3", JSON "\"rows\": 3", XML "<rows>3</rows>".
  static const std::regex dimension("\\b(rows|cols)\"?\\s*[:=>]\\s*\"?\\s*");
  if (text.find("opencv-nd-matrix") != std::string::npos)
    throw std::runtime_error(path + ": an n-dimensional matrix is no calibration matrix");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), dimension); it != std::sregex_iterator(); ++it) {
    const std::size_t at = static_cast<std::size_t>(it->position(0) + it->length(0));
    std::size_t digits = 0;
    while (at + digits < text.size() && std::isdigit(static_cast<unsigned char>(text[at + digits]))) ++digits;
    if (digits == 0 || digits > 2 || std::stoi(text.substr(at, digits)) > 16) {
      throw std::runtime_error(path + ": " + std::string((*it)[1]) + " '" +
                               text.substr(at, std::min<std::size_t>(8, text.size() - at)) +
                               "' is no calibration matrix's (an integer 1..16)");
    }
  }
}

StereoCalibration load_opencv_stereo(const std::string& intrinsics_yml, const std::string& extrinsics_yml) {
  for (const auto& p : {intrinsics_yml, extrinsics_yml}) {
    if (!std::filesystem::exists(p)) throw std::runtime_error(p + ": no such calibration file");
    check_opencv_calibration_file(p);
  }
  cv::FileStorage fi, fe;
  try {
    fi.open(intrinsics_yml, cv::FileStorage::READ);
    fe.open(extrinsics_yml, cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(intrinsics_yml + " / " + extrinsics_yml + ": cannot parse (" + e.msg + ")");
  }
  if (!fi.isOpened()) throw std::runtime_error(intrinsics_yml + ": cannot open");
  if (!fe.isOpened()) throw std::runtime_error(extrinsics_yml + ": cannot open");
  StereoCalibration s;
  s.left.K = read_cv<cv::Matx33d>(fi, intrinsics_yml, "M1");
  s.right.K = read_cv<cv::Matx33d>(fi, intrinsics_yml, "M2");
  s.left.D = read_distortion(fi, intrinsics_yml, "D1");
  s.right.D = read_distortion(fi, intrinsics_yml, "D2");
  // stereo_calib writes no image size: vfix calibrate adds width/height; otherwise use 2 * (cx, cy).
  int w = 0, h = 0;
  fi["width"] >> w;
  fi["height"] >> h;
  if (w <= 0 || h <= 0) {
    w = static_cast<int>(std::lround(2 * s.left.K(0, 2)));
    h = static_cast<int>(std::lround(2 * s.left.K(1, 2)));
  }
  s.left.image_size = s.right.image_size = cv::Size(w, h);
  s.R_right_left = read_cv<cv::Matx33d>(fe, extrinsics_yml, "R");
  const auto T = read_cv<cv::Matx31d>(fe, extrinsics_yml, "T");
  s.T_right_left_m = cv::Vec3d(T(0), T(1), T(2));
  s.left.R = read_cv<cv::Matx33d>(fe, extrinsics_yml, "R1");
  s.right.R = read_cv<cv::Matx33d>(fe, extrinsics_yml, "R2");
  s.left.P = read_cv<cv::Matx34d>(fe, extrinsics_yml, "P1");
  s.right.P = read_cv<cv::Matx34d>(fe, extrinsics_yml, "P2");
  for (CameraInfo* c : {&s.left, &s.right}) {
    c->distortion_model = c->D.size() <= 5 ? "plumb_bob" : "rational_polynomial";
    if (c->D.size() == 4) c->D.push_back(0.0);
    if (c->D.size() > 8)
      throw std::runtime_error(intrinsics_yml + ": D1/D2: more than 8 coefficients is not supported");
    if (c->D.size() > 5 && c->D.size() < 8) c->D.resize(8, 0.0);
  }
  s.left.camera_name = "left";
  s.right.camera_name = "right";
  try {
    s.validate(intrinsics_yml + " + " + extrinsics_yml);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  return s;
}

void write_opencv_stereo(const StereoCalibration& s, const std::string& intrinsics_yml,
                         const std::string& extrinsics_yml) {
  cv::FileStorage fi(intrinsics_yml, cv::FileStorage::WRITE);
  if (!fi.isOpened()) throw std::runtime_error(intrinsics_yml + ": cannot write");
  fi << "M1" << cv::Mat(s.left.K) << "D1" << cv::Mat(s.left.D) << "M2" << cv::Mat(s.right.K) << "D2"
     << cv::Mat(s.right.D) << "width" << s.left.image_size.width << "height" << s.left.image_size.height;
  cv::FileStorage fe(extrinsics_yml, cv::FileStorage::WRITE);
  if (!fe.isOpened()) throw std::runtime_error(extrinsics_yml + ": cannot write");
  fe << "R" << cv::Mat(s.R_right_left.value_or(cv::Matx33d::eye())) << "T"
     << cv::Mat(s.T_right_left_m.value_or(cv::Vec3d(-s.baseline_m(), 0, 0))) << "R1" << cv::Mat(s.left.R) << "R2"
     << cv::Mat(s.right.R) << "P1" << cv::Mat(s.left.P) << "P2" << cv::Mat(s.right.P) << "Q" << cv::Mat(s.Q());
}

StereoCalibration load_stereo_calibration(const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path p(dir);
  if (fs::exists(p / "left.yaml") || fs::exists(p / "right.yaml")) {
    return load_ros_stereo((p / "left.yaml").string(), (p / "right.yaml").string());
  }
  if (fs::exists(p / "intrinsics.yml") || fs::exists(p / "extrinsics.yml")) {
    return load_opencv_stereo((p / "intrinsics.yml").string(), (p / "extrinsics.yml").string());
  }
  throw std::runtime_error(dir + ": no stereo calibration: expected " + (p / "left.yaml").string() + " + " +
                           (p / "right.yaml").string() + " (ROS camera_info) or " + (p / "intrinsics.yml").string() +
                           " + " + (p / "extrinsics.yml").string() + " (OpenCV)");
}

StereoCalibration load_dataset_calibration(const std::string& dir) {
  return load_stereo_calibration((std::filesystem::path(dir) / "calib").string());
}

}  // namespace vfix::perception
