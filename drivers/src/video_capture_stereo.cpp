#include "vfix/drivers/video_capture_stereo.hpp"

#include <cctype>
#include <opencv2/videoio.hpp>
#include <stdexcept>

#include "net/udp_socket.hpp"

namespace vfix::drivers {

namespace {

bool all_digits(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return true;
}

class VideoCaptureStereo final : public devices::StereoSource {
 public:
  VideoCaptureStereo(const std::string& left, const std::string& right) : left_name_(left), right_name_(right) {
    open(left_, left);
    open(right_, right);
  }
  bool next(devices::StereoFrame& out, double) override {
    // Grab both first, decode after: the two exposures are as close as the devices allow.
    const bool l = left_.grab(), r = right_.grab();
    if (!l || !r || !left_.retrieve(out.left) || !right_.retrieve(out.right)) {
      figures_.failed += (l ? 0 : 1) + (r ? 0 : 1);
      return false;
    }
    out.stamp_s = net::now_s();
    out.index = figures_.pairs++;
    return true;
  }
  devices::StereoSourceFigures figures() const override { return figures_; }
  std::string describe() const override {
    return "video capture: left '" + left_name_ + "', right '" + right_name_ + "'";
  }

 private:
  static void open(cv::VideoCapture& cap, const std::string& name) {
    const bool ok = all_digits(name) ? cap.open(std::stoi(name), cv::CAP_V4L2) : cap.open(name);
    if (!ok)
      throw std::runtime_error("video capture: cannot open '" + name + "' (a V4L2 index such as 0, or a device path)");
  }
  std::string left_name_, right_name_;
  cv::VideoCapture left_, right_;
  devices::StereoSourceFigures figures_;
};

}  // namespace

std::unique_ptr<devices::StereoSource> open_video_capture_stereo(const std::string& left, const std::string& right) {
  return std::make_unique<VideoCaptureStereo>(left, right);
}

}  // namespace vfix::drivers
