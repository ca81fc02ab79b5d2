#include "vfix/sim/perception_worker.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "vfix/pipeline/fixture_pipeline.hpp"
#include "vfix/sim/stereo_camera.hpp"
#include "vfix/teleop/log_figures.hpp"

namespace vfix::sim {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

PerceptionWorker::PerceptionWorker(const sim::SimWorld& world, const sim::StereoRigSpec& rig,
                                   const perception::DetectorConfig& detector, const constraints::TaskConfig& task,
                                   core::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv,
                                   const std::string& first_frame_png)
    : mjcf_(world.mjcf_path()),
      rig_(rig),
      detector_config_(detector),
      task_(task),
      out_(out),
      fixtures_csv_path_(fixtures_csv),
      first_frame_png_(first_frame_png) {
  if (!std::ofstream(fixtures_csv)) throw std::runtime_error(fixtures_csv + ": cannot write");
  world.copy_joint_positions(&offered_.qpos);  // sizes every frame once: offer() then copies in place
  mailbox_ = std::make_unique<core::LatestValue<Frame>>(offered_);
  render_ms_.reserve(4096);
  detect_ms_.reserve(4096);
  thread_ = std::thread([this] { run(); });
}

PerceptionWorker::~PerceptionWorker() { stop(); }

void PerceptionWorker::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

void PerceptionWorker::offer(double stamp_s, const sim::SimWorld& world) noexcept {
  offered_.stamp_s = stamp_s;
  offered_.T_base_camera = world.T_base_camera();
  world.copy_joint_positions(&offered_.qpos);  // same size as at construction: no allocation
  if (mailbox_->write(offered_)) dropped_.fetch_add(1, std::memory_order_relaxed);
}

void PerceptionWorker::wait_processed(double stamp_s) const {
  while (processed_stamp_.load(std::memory_order_acquire) < stamp_s && !failed()) {
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

std::string PerceptionWorker::error() const { return failed() ? error_ : std::string(); }

PerceptionStats PerceptionWorker::stats() const {
  PerceptionStats s;
  s.frames = frames_;
  s.dropped = dropped_.load();
  s.render_ms_median = teleop::median(render_ms_);
  s.detect_ms_median = teleop::median(detect_ms_);
  return s;
}

void PerceptionWorker::run() {
  try {
    // The OpenGL context belongs to this thread: made here, used only here.
    sim::SimStereoCamera camera(mjcf_, rig_);
    pipeline::FixturePipeline fixture_pipeline(rig_.calibration(), detector_config_, task_, out_, fixtures_csv_path_);
    cv::Mat left, right;
    while (running_.load(std::memory_order_relaxed)) {
      const Frame* taken = mailbox_->take();
      if (!taken) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;
      }
      const Frame& frame = *taken;  // stays put until the next take()

      auto t0 = std::chrono::steady_clock::now();
      camera.set_joint_positions(frame.qpos);
      camera.render(frame.T_base_camera, &left, &right);
      render_ms_.push_back(ms_since(t0));
      if (frames_ == 0 && !first_frame_png_.empty()) cv::imwrite(first_frame_png_, left);
      t0 = std::chrono::steady_clock::now();
      fixture_pipeline.process(frame.stamp_s, left, right, frame.T_base_camera);
      detect_ms_.push_back(ms_since(t0));
      ++frames_;
      processed_stamp_.store(frame.stamp_s, std::memory_order_release);
    }
  } catch (const std::exception& e) {
    error_ = e.what();
    failed_.store(true, std::memory_order_release);
  }
}

}  // namespace vfix::sim
