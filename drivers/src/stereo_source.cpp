// The stereo sources that need no camera SDK: OpenCV VideoCapture devices and a recorded dataset.
#include "vfix/drivers/stereo_source.hpp"

#include <cctype>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <stdexcept>

#include "net/udp_socket.hpp"
#include "vfix/perception/dataset.hpp"

namespace vfix::drivers {

namespace {

bool all_digits(const std::string& s) {
  if (s.empty()) return false;
  for (const char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return false;
  return true;
}

class VideoCaptureStereo final : public StereoSource {
 public:
  VideoCaptureStereo(const std::string& left, const std::string& right) : left_name_(left), right_name_(right) {
    open(left_, left);
    open(right_, right);
  }
  bool next(StereoFrame& out, double) override {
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
  StereoSourceFigures figures() const override { return figures_; }
  std::string describe() const override { return "video capture: left '" + left_name_ + "', right '" + right_name_ + "'"; }

 private:
  static void open(cv::VideoCapture& cap, const std::string& name) {
    const bool ok = all_digits(name) ? cap.open(std::stoi(name), cv::CAP_V4L2) : cap.open(name);
    if (!ok) throw std::runtime_error("video capture: cannot open '" + name + "' (a V4L2 index such as 0, or a device path)");
  }
  std::string left_name_, right_name_;
  cv::VideoCapture left_, right_;
  StereoSourceFigures figures_;
};

class DatasetStereo final : public StereoSource {
 public:
  DatasetStereo(const std::string& dir, bool real_time) : dataset_(perception::load_dataset(dir)), real_time_(real_time) {}
  bool next(StereoFrame& out, double) override {
    if (next_ >= dataset_.frames.size()) return false;
    const perception::DatasetFrame& f = dataset_.frames[next_];
    if (real_time_) {
      if (next_ == 0) start_s_ = net::now_s() - f.stamp_s;
      net::sleep_until_s(start_s_ + f.stamp_s);
    }
    out.left = cv::imread(f.left_path, cv::IMREAD_COLOR);
    out.right = cv::imread(f.right_path, cv::IMREAD_COLOR);
    if (out.left.empty() || out.right.empty()) throw std::runtime_error("dataset: cannot read " + (out.left.empty() ? f.left_path : f.right_path));
    out.stamp_s = f.stamp_s;
    out.index = figures_.pairs++;
    ++next_;
    return true;
  }
  StereoSourceFigures figures() const override { return figures_; }
  std::string describe() const override { return "dataset '" + dataset_.dir + "' (" + std::to_string(dataset_.frames.size()) + " frames)"; }

 private:
  perception::Dataset dataset_;
  bool real_time_;
  std::size_t next_ = 0;
  double start_s_ = 0;
  StereoSourceFigures figures_;
};

}  // namespace

std::unique_ptr<StereoSource> open_video_capture_stereo(const std::string& left, const std::string& right) {
  return std::make_unique<VideoCaptureStereo>(left, right);
}

std::unique_ptr<StereoSource> open_dataset_stereo(const std::string& dir, bool real_time) {
  return std::make_unique<DatasetStereo>(dir, real_time);
}

}  // namespace vfix::drivers
