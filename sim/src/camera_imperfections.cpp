#include "vfix/sim/camera_imperfections.hpp"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace vfix::sim {

namespace {

void check_range(const double (&r)[2], const char* name) {
  if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && r[0] >= 0 && r[0] <= r[1]))
    throw std::invalid_argument(std::string(name) + ": need 0 <= MIN <= MAX, finite");
}

double draw_in(std::mt19937& rng, const double (&r)[2]) {
  return r[0] < r[1] ? std::uniform_real_distribution<double>(r[0], r[1])(rng) : r[0];
}

Eigen::Vector3d random_axis(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d a(n(rng), n(rng), n(rng));
  return a.norm() > 1e-9 ? a.normalized() : Eigen::Vector3d::UnitZ();
}

}  // namespace

void CameraImperfectionRanges::validate() const {
  check_range(blur_sigma_px, "blur");
  check_range(noise_sd, "noise");
  const bool no_jpeg = jpeg_quality[0] == 0 && jpeg_quality[1] == 0;
  if (!no_jpeg && !(jpeg_quality[0] >= 1 && jpeg_quality[0] <= jpeg_quality[1] && jpeg_quality[1] <= 100))
    throw std::invalid_argument("JPEG quality: need 0 0 (none) or 1 <= MIN <= MAX <= 100");
  for (const auto& [v, name] : {std::pair{stereo_error_px, "stereo error"}, std::pair{pose_error_m, "pose error [m]"},
                                std::pair{pose_error_rad, "pose error [rad]"}}) {
    if (!(std::isfinite(v) && v >= 0)) throw std::invalid_argument(std::string(name) + ": need a finite value >= 0");
  }
}

CameraImperfections CameraImperfectionRanges::draw(std::mt19937& rng, double focal_px) const {
  validate();
  CameraImperfections c;
  c.blur_sigma_px = draw_in(rng, blur_sigma_px);
  c.noise_sd = draw_in(rng, noise_sd);
  if (jpeg_quality[1] > 0) c.jpeg_quality = std::uniform_int_distribution<int>(jpeg_quality[0], jpeg_quality[1])(rng);
  const auto uniform = [&rng](double hi) { return hi > 0 ? std::uniform_real_distribution<double>(0, hi)(rng) : 0.0; };
  // An angle a turns the central ray by about f * a pixels.
  c.T_calibrated_right_true_right.linear() =
      Eigen::AngleAxisd(uniform(stereo_error_px) / focal_px, random_axis(rng)).toRotationMatrix();
  c.T_stated_true_left.linear() = Eigen::AngleAxisd(uniform(pose_error_rad), random_axis(rng)).toRotationMatrix();
  c.T_stated_true_left.translation() = uniform(pose_error_m) * random_axis(rng);
  return c;
}

void degrade_image(const CameraImperfections& c, std::mt19937& rng, cv::Mat* image) {
  if (c.blur_sigma_px > 0) cv::GaussianBlur(*image, *image, cv::Size(0, 0), c.blur_sigma_px);
  if (c.noise_sd > 0) {
    cv::Mat noise(image->size(), CV_32FC(image->channels()));
    cv::theRNG().state = rng();  // cv::randn draws from OpenCV's generator: seeded from ours
    cv::randn(noise, 0.0, c.noise_sd);
    cv::Mat f;
    image->convertTo(f, CV_32F);
    f += noise;
    f.convertTo(*image, CV_8U);  // saturates
  }
  if (c.jpeg_quality > 0) {
    std::vector<uchar> bytes;
    cv::imencode(".jpg", *image, bytes, {cv::IMWRITE_JPEG_QUALITY, c.jpeg_quality});
    *image = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  }
}

}  // namespace vfix::sim
