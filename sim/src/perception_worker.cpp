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
                                   const std::string& first_frame_png, PerceptionHooks hooks)
    : mjcf_(world.mjcf_path()),
      rig_(rig),
      detector_config_(detector),
      task_(task),
      out_(out),
      fixtures_csv_path_(fixtures_csv),
      first_frame_png_(first_frame_png),
      hooks_(std::move(hooks)) {
  if (hooks_.detect && !std::ofstream(fixtures_csv)) throw std::runtime_error(fixtures_csv + ": cannot write");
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
  offered_.T_base_tool = world.T_base_tool();
  world.copy_joint_positions(&offered_.qpos);  // same size as at construction: no allocation
  if (mailbox_->write(offered_)) dropped_.fetch_add(1, std::memory_order_relaxed);
}

bool PerceptionWorker::wait_processed(double stamp_s, double timeout_s) const {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(std::min(timeout_s, 1e6));
  // The stamp may come back through another clock's rounding (ROS time in nanoseconds).
  while (processed_stamp_.load(std::memory_order_acquire) < stamp_s - 1e-6 && !failed()) {
    if (std::chrono::steady_clock::now() > end) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

void PerceptionWorker::mark_processed(double stamp_s) noexcept {
  processed_stamp_.store(stamp_s, std::memory_order_release);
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
    std::unique_ptr<pipeline::FixturePipeline> fixture_pipeline;
    if (hooks_.detect) {
      fixture_pipeline = std::make_unique<pipeline::FixturePipeline>(rig_.calibration(), detector_config_, task_, out_,
                                                                     fixtures_csv_path_);
    }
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
      if (hooks_.on_frame) hooks_.on_frame(frame.stamp_s, left, right, frame.T_base_tool);
      ++frames_;
      if (!fixture_pipeline) {
        if (hooks_.on_view) hooks_.on_view(frame.stamp_s, left, frame.T_base_camera, frame.T_base_tool, nullptr);
        continue;
      }
      t0 = std::chrono::steady_clock::now();
      const auto fixtures = fixture_pipeline->process(frame.stamp_s, left, right, frame.T_base_camera);
      detect_ms_.push_back(ms_since(t0));
      if (hooks_.on_parts)
        hooks_.on_parts(frame.stamp_s, fixture_pipeline->last_parts(), *fixtures, fixture_pipeline->last_result());
      if (hooks_.on_view) hooks_.on_view(frame.stamp_s, left, frame.T_base_camera, frame.T_base_tool, fixtures.get());
      processed_stamp_.store(frame.stamp_s, std::memory_order_release);
    }
  } catch (const std::exception& e) {
    error_ = e.what();
    failed_.store(true, std::memory_order_release);
  }
}

}  // namespace vfix::sim
