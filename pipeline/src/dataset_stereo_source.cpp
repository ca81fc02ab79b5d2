#include "vfix/pipeline/dataset_stereo_source.hpp"

#include <chrono>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <thread>

#include "vfix/perception/dataset.hpp"

namespace vfix::pipeline {

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

class DatasetStereo final : public devices::StereoSource {
 public:
  DatasetStereo(const std::string& dir, bool real_time)
      : dataset_(perception::load_dataset(dir)), real_time_(real_time) {}
  bool next(devices::StereoFrame& out, double) override {
    if (next_ >= dataset_.frames.size()) return false;
    const perception::DatasetFrame& f = dataset_.frames[next_];
    if (real_time_) {
      if (next_ == 0) start_s_ = now_s() - f.stamp_s;
      std::this_thread::sleep_until(
          std::chrono::steady_clock::time_point(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
              std::chrono::duration<double>(start_s_ + f.stamp_s))));
    }
    out.left = perception::read_image(f.left_path, cv::IMREAD_COLOR);
    out.right = perception::read_image(f.right_path, cv::IMREAD_COLOR);
    if (out.left.empty() || out.right.empty())
      throw std::runtime_error("dataset: cannot read " + (out.left.empty() ? f.left_path : f.right_path));
    out.stamp_s = f.stamp_s;
    out.index = figures_.pairs++;
    ++next_;
    return true;
  }
  devices::StereoSourceFigures figures() const override { return figures_; }
  std::string describe() const override {
    return "dataset '" + dataset_.dir + "' (" + std::to_string(dataset_.frames.size()) + " frames)";
  }

 private:
  perception::Dataset dataset_;
  bool real_time_;
  std::size_t next_ = 0;
  double start_s_ = 0;
  devices::StereoSourceFigures figures_;
};

}  // namespace

std::unique_ptr<devices::StereoSource> open_dataset_stereo(const std::string& dir, bool real_time) {
  return std::make_unique<DatasetStereo>(dir, real_time);
}

}  // namespace vfix::pipeline
