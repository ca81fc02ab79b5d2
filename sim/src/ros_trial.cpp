#include "ros_trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "vfix/core/latest_value.hpp"
#include "vfix/core/log_histogram.hpp"
#include "vfix/pipeline/fixture_pipeline.hpp"

#if VFIX_HAVE_ROS
#include "vfix/ros/camera_publisher.hpp"
#include "vfix/ros/part_publisher.hpp"
#include "vfix/ros/part_set_subscriber.hpp"
#include "vfix/ros/session_publisher.hpp"
#endif

namespace vfix::sim {

#if VFIX_HAVE_ROS

struct RosTrial::Impl {
  RosConfig config;
  bool lockstep = true;
  std::unique_ptr<ros_bridge::UseSimTime> use_sim_time;
  std::int64_t offset_ns = 0;  // ROS time of the session's t = 0
  std::atomic<std::int64_t> now_ns{0};
  core::LatestValue<RosLoopSample> mailbox{RosLoopSample{}};
  std::unique_ptr<ros_bridge::StereoCameraPublisher> camera;
  std::unique_ptr<ros_bridge::PartPublisher> parts;
  std::unique_ptr<ros_bridge::SessionPublisher> state;
  std::unique_ptr<ros_bridge::ClockPublisher> clock;
  std::unique_ptr<pipeline::FixturePublisher> fixtures_from_topic;
  std::unique_ptr<ros_bridge::PartSetSubscriber> subscriber;
  mutable std::mutex mutex;  // the subscriber's thread and figures()
  std::string error;
  std::uint64_t refused = 0;
  bool stopped = false;
  // Parts from the topic: the last pair published, to send again when its PartSet does not come.
  std::mutex last_mutex;
  cv::Mat last_left, last_right;
  Eigen::Isometry3d last_T_base_tool = Eigen::Isometry3d::Identity();
  double last_t_s = -1;
  std::atomic<std::uint64_t> resent{0};
  RosFigures final_figures;

  std::int64_t stamp_ns(double t_s) const { return offset_ns + static_cast<std::int64_t>(std::llround(t_s * 1e9)); }
};

RosTrial::RosTrial(const RosConfig& config, const perception::StereoCalibration& calibration,
                   const Eigen::Isometry3d& T_tool_camera, const perception::DetectorConfig& detector, bool lockstep)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.config = config;
  s.lockstep = lockstep;
  ros_bridge::init_ros_node("vfix_teleop_sim", 10.0);
  // Nodes started after this follow /clock when lock-stepped (the session's time, not the wall's);
  // put back as it was when the session ends.
  s.use_sim_time = std::make_unique<ros_bridge::UseSimTime>(lockstep);
  const auto wall_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  s.offset_ns = wall_ns - wall_ns % 1000000;  // whole milliseconds: the stamps read well
  s.now_ns = s.offset_ns;

  ros_bridge::CameraPublisherOptions camera;
  camera.topics.base_frame = config.base_frame;
  camera.T_tool_camera = T_tool_camera;
  s.camera = std::make_unique<ros_bridge::StereoCameraPublisher>(calibration, camera);
  if (!config.parts_from_topic) s.parts = std::make_unique<ros_bridge::PartPublisher>(config.base_frame, detector);
  ros_bridge::SessionPublisherOptions state;
  state.publish_tool_tf = false;  // the camera's publisher puts base -> tool on /tf
  state.clock_ns = [&s] { return s.now_ns.load(std::memory_order_relaxed); };
  s.state = std::make_unique<ros_bridge::SessionPublisher>(
      config.base_frame, camera.tool_frame, 50.0,
      [&s](ros_bridge::SessionSample* x) {
        const RosLoopSample* p = s.mailbox.take();
        if (!p) return false;
        ros_bridge::fill_session_sample(*p, x);
        return true;
      },
      state);
  if (lockstep) s.clock = std::make_unique<ros_bridge::ClockPublisher>([&s] { return s.now_ns.load(); });
}

RosTrial::~RosTrial() { stop(); }

PerceptionHooks RosTrial::hooks() {
  Impl& s = *impl_;
  PerceptionHooks h;
  h.on_frame = [&s](double t_s, const cv::Mat& left, const cv::Mat& right, const Eigen::Isometry3d& T_base_tool) {
    s.camera->publish(s.stamp_ns(t_s), left, right, T_base_tool);
    if (!s.config.parts_from_topic) return;
    std::lock_guard<std::mutex> lock(s.last_mutex);
    left.copyTo(s.last_left);
    right.copyTo(s.last_right);
    s.last_T_base_tool = T_base_tool;
    s.last_t_s = t_s;
  };
  h.detect = !s.config.parts_from_topic;
  if (h.detect) {
    h.on_parts = [&s](double t_s, const constraints::PartSet& parts, const constraints::FixtureSet& fixtures,
                      const perception::FrameResult& result) {
      s.parts->publish(s.stamp_ns(t_s), parts, &fixtures);
      s.parts->publish_cloud(s.stamp_ns(t_s), result.cut_points_base);
    };
  }
  return h;
}

void RosTrial::take_parts_from_topic(const constraints::TaskConfig& task,
                                     core::SnapshotChannel<constraints::FixtureSet>& out,
                                     const std::string& fixtures_csv, std::function<void(double)> delivered) {
  Impl& s = *impl_;
  s.fixtures_from_topic = std::make_unique<pipeline::FixturePublisher>(task, out, fixtures_csv);
  // Lock-stepped, the session waits for each frame's PartSet, so none is stale: ages are on the
  // session's clock, which stands still while it waits.
  const double max_age_s = s.lockstep ? 1e9 : 0.5;
  s.subscriber = std::make_unique<ros_bridge::PartSetSubscriber>(
      s.config.parts_topic, s.config.base_frame, max_age_s,
      [&s, delivered = std::move(delivered), last_stamp_s = -1.0](const constraints::PartSet& parts) mutable {
        constraints::PartSet in_session_time = parts;
        in_session_time.stamp_s = parts.stamp_s - 1e-9 * static_cast<double>(s.offset_ns);
        // A frame sent again can be answered twice: its fixtures count once.
        if (in_session_time.stamp_s <= last_stamp_s + 1e-6) return;
        last_stamp_s = in_session_time.stamp_s;
        try {
          s.fixtures_from_topic->publish(in_session_time);
        } catch (const std::invalid_argument& e) {
          std::lock_guard<std::mutex> lock(s.mutex);
          ++s.refused;
          s.error = e.what();
          return;
        }
        delivered(in_session_time.stamp_s);
      },
      10.0, [&s] { return 1e-9 * static_cast<double>(s.now_ns.load()); });
  // The first frame must not go out before the node listens to every topic and we to its parts.
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(s.config.wait_s);
  auto next_note = std::chrono::steady_clock::now();
  while (!(s.camera->every_topic_subscribed() && s.subscriber->connected())) {
    if (std::chrono::steady_clock::now() > end) {
      throw std::runtime_error("teleop --ros: after " + std::to_string(s.config.wait_s) + " s, " +
                               (s.camera->every_topic_subscribed() ? std::string("no publisher of ")
                                                                   : std::string("nobody subscribes the images; ")) +
                               s.config.parts_topic + (s.subscriber->connected() ? " is connected" : " is missing") +
                               " (start vfix perception-node on this master)");
    }
    if (std::chrono::steady_clock::now() >= next_note) {
      std::fprintf(stderr, "teleop --ros: waiting for a node on the images and %s (vfix perception-node)\n",
                   s.config.parts_topic.c_str());
      next_note += std::chrono::seconds(5);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

bool RosTrial::resend(double t_s) {
  Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.last_mutex);
  if (s.last_t_s != t_s) return false;
  s.camera->publish(s.stamp_ns(t_s), s.last_left, s.last_right, s.last_T_base_tool);
  s.resent.fetch_add(1);
  return true;
}

void RosTrial::sample(double t_s, const RosLoopSample& state) noexcept {
  impl_->now_ns.store(impl_->stamp_ns(t_s), std::memory_order_relaxed);
  impl_->mailbox.write(state);
}

void RosTrial::stop() {
  Impl& s = *impl_;
  if (s.stopped) return;
  s.stopped = true;
  RosFigures& f = s.final_figures;
  f.frames_published = s.camera->pairs_published() - s.resent.load();
  f.frames_resent = s.resent.load();
  if (s.clock) f.clock_messages = s.clock->published();
  if (s.state) f.states_published = s.state->published();
  if (s.subscriber) {
    const ros_bridge::PartSetSubscriberFigures p = s.subscriber->figures();
    f.part_sets_received = p.received;
    f.part_set_age_p50_s = p.ages_s.count() ? p.ages_s.quantile(0.5) : 0;
    f.part_set_age_max_s = p.ages_s.count() ? p.ages_s.quantile(1.0) : 0;
    std::lock_guard<std::mutex> lock(s.mutex);
    f.part_sets_refused = p.refused + s.refused;
    if (s.error.empty()) s.error = s.subscriber->last_error();
  }
  s.subscriber.reset();  // no more deliveries from here on
  s.clock.reset();
  s.state.reset();
}

RosFigures RosTrial::figures() const { return impl_->final_figures; }

std::string RosTrial::last_error() const {
  const Impl& s = *impl_;
  std::lock_guard<std::mutex> lock(s.mutex);
  return s.error;
}

#else

struct RosTrial::Impl {};

RosTrial::RosTrial(const RosConfig&, const perception::StereoCalibration&, const Eigen::Isometry3d&,
                   const perception::DetectorConfig&, bool) {
  throw std::runtime_error(
      "teleop --ros: this vfix was built without ROS (scripts/install-deps.sh installs ROS 1; CMake option VFIX_ROS)");
}
RosTrial::~RosTrial() = default;
PerceptionHooks RosTrial::hooks() { return {}; }
void RosTrial::take_parts_from_topic(const constraints::TaskConfig&, core::SnapshotChannel<constraints::FixtureSet>&,
                                     const std::string&, std::function<void(double)>) {}
bool RosTrial::resend(double) { return false; }
void RosTrial::sample(double, const RosLoopSample&) noexcept {}
void RosTrial::stop() {}
RosFigures RosTrial::figures() const { return {}; }
std::string RosTrial::last_error() const { return {}; }

#endif

}  // namespace vfix::sim
