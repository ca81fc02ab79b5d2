#include "vfix/teleop/sim/perception_worker.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>

#include "vfix/drivers/sim_stereo_camera.hpp"
#include "vfix/teleop/fixture_pipeline.hpp"
#include "vfix/teleop/log_figures.hpp"

namespace vfix::teleop::sim {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

PerceptionWorker::PerceptionWorker(const drivers::SimWorld& world, const drivers::StereoRigSpec& rig,
                                   const perception::DetectorConfig& detector, const constraints::TaskConfig& task,
                                   constraints::SnapshotChannel<constraints::FixtureSet>& out, const std::string& fixtures_csv,
                                   const std::string& first_frame_png)
    : mjcf_(world.mjcf_path()),
      rig_(rig),
      detector_config_(detector),
      task_(task),
      out_(out),
      fixtures_csv_path_(fixtures_csv),
      first_frame_png_(first_frame_png) {
  if (!std::ofstream(fixtures_csv)) throw std::runtime_error(fixtures_csv + ": cannot write");
  world.copy_joint_positions(&slot_.qpos);  // sizes the slot once: offer() then copies in place
  render_ms_.reserve(4096);
  detect_ms_.reserve(4096);
  thread_ = std::thread([this] { run(); });
}

PerceptionWorker::~PerceptionWorker() { stop(); }

void PerceptionWorker::stop() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
}

bool PerceptionWorker::offer(double stamp_s, const drivers::SimWorld& world) noexcept {
  int state = mailbox_.load(std::memory_order_acquire);
  // Empty, or full with an older frame the worker has not taken yet: (over)write it.
  while (state == kEmpty || state == kFull) {
    if (mailbox_.compare_exchange_weak(state, kWriting, std::memory_order_acq_rel)) {
      if (state == kFull) dropped_.fetch_add(1, std::memory_order_relaxed);
      slot_.stamp_s = stamp_s;
      slot_.T_base_camera = world.T_base_camera();
      world.copy_joint_positions(&slot_.qpos);  // same size as at construction: no allocation
      mailbox_.store(kFull, std::memory_order_release);
      return true;
    }
  }
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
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
  s.render_ms_median = median(render_ms_);
  s.detect_ms_median = median(detect_ms_);
  return s;
}

void PerceptionWorker::run() {
  try {
    // The OpenGL context belongs to this thread: made here, used only here.
    drivers::SimStereoCamera camera(mjcf_, rig_);
    FixturePipeline pipeline(rig_.calibration(), detector_config_, task_, out_, fixtures_csv_path_);
    Frame frame;
    frame.qpos.reserve(slot_.qpos.size());
    cv::Mat left, right;
    while (running_.load(std::memory_order_relaxed)) {
      int expected = kFull;
      if (!mailbox_.compare_exchange_strong(expected, kReading, std::memory_order_acq_rel)) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        continue;
      }
      frame.stamp_s = slot_.stamp_s;
      frame.T_base_camera = slot_.T_base_camera;
      frame.qpos = slot_.qpos;
      mailbox_.store(kEmpty, std::memory_order_release);

      auto t0 = std::chrono::steady_clock::now();
      camera.set_joint_positions(frame.qpos);
      camera.render(frame.T_base_camera, &left, &right);
      render_ms_.push_back(ms_since(t0));
      if (frames_ == 0 && !first_frame_png_.empty()) cv::imwrite(first_frame_png_, left);
      t0 = std::chrono::steady_clock::now();
      pipeline.process(frame.stamp_s, left, right, frame.T_base_camera);
      detect_ms_.push_back(ms_since(t0));
      ++frames_;
      processed_stamp_.store(frame.stamp_s, std::memory_order_release);
    }
  } catch (const std::exception& e) {
    error_ = e.what();
    failed_.store(true, std::memory_order_release);
  }
}

}  // namespace vfix::teleop::sim
