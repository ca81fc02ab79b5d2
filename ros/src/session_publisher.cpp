#include "vfix/ros/session_publisher.hpp"

#include <geometry_msgs/WrenchStamped.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <tf2_ros/transform_broadcaster.h>
#include <vfix_msgs/SessionState.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "conversions.hpp"

namespace vfix::ros_bridge {

struct SessionPublisher::Impl {
  std::atomic<bool> running{true};
  std::atomic<std::uint64_t> published{0};
  std::thread thread;
};

SessionPublisher::SessionPublisher(const std::string& base_frame, const std::string& tool_frame, double rate_hz,
                                   std::function<bool(SessionSample*)> sample, SessionPublisherOptions options)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.thread = std::thread([&s, base_frame, tool_frame, rate_hz, sample = std::move(sample), options] {
    ::ros::NodeHandle nh;
    tf2_ros::TransformBroadcaster tf;
    ::ros::Publisher force = nh.advertise<geometry_msgs::WrenchStamped>("/vfix/guidance_force", 10);
    ::ros::Publisher state = nh.advertise<vfix_msgs::SessionState>("/vfix/session", 10);
    const auto period = std::chrono::duration<double>(1.0 / rate_hz);
    auto next = std::chrono::steady_clock::now();
    SessionSample x;
    while (s.running.load() && ::ros::ok()) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
      if (!sample(&x)) continue;
      ::ros::Time now = ::ros::Time::now();
      if (options.clock_ns) now.fromNSec(static_cast<std::uint64_t>(options.clock_ns()));
      if (options.publish_tool_tf) {
        geometry_msgs::TransformStamped pose;
        pose.header.stamp = now;
        pose.header.frame_id = base_frame;
        pose.child_frame_id = tool_frame;
        pose.transform = to_transform(x.T_base_tool);
        tf.sendTransform(pose);
      }
      geometry_msgs::WrenchStamped w;
      w.header.stamp = now;
      w.header.frame_id = tool_frame;
      const Eigen::Vector3d F_tool_N = x.T_base_tool.linear().transpose() * x.F_guidance_base_N;
      w.wrench.force.x = F_tool_N.x();
      w.wrench.force.y = F_tool_N.y();
      w.wrench.force.z = F_tool_N.z();
      force.publish(w);
      vfix_msgs::SessionState m;
      m.header.stamp = now;
      m.header.frame_id = base_frame;
      m.phase = x.phase;
      m.guidance_weight = x.guidance_weight;
      m.parts_age_s = x.parts_age_s;
      m.guidance_force.x = x.F_guidance_base_N.x();
      m.guidance_force.y = x.F_guidance_base_N.y();
      m.guidance_force.z = x.F_guidance_base_N.z();
      m.tool_position.x = x.T_base_tool.translation().x();
      m.tool_position.y = x.T_base_tool.translation().y();
      m.tool_position.z = x.T_base_tool.translation().z();
      m.master_tank_J = x.master_tank_J;
      m.slave_tank_J = x.slave_tank_J;
      state.publish(m);
      s.published.fetch_add(1);
    }
  });
}

SessionPublisher::~SessionPublisher() {
  impl_->running = false;
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::uint64_t SessionPublisher::published() const { return impl_->published.load(); }

struct ClockPublisher::Impl {
  std::atomic<bool> running{true};
  std::atomic<std::uint64_t> published{0};
  std::thread thread;
};

ClockPublisher::ClockPublisher(std::function<std::int64_t()> now_ns, double period_s)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.thread = std::thread([&s, now_ns = std::move(now_ns), period_s] {
    ::ros::NodeHandle nh;
    ::ros::Publisher clock = nh.advertise<rosgraph_msgs::Clock>("/clock", 10);
    const auto period =
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(period_s));
    std::int64_t last = -1;
    while (s.running.load() && ::ros::ok()) {
      std::this_thread::sleep_for(period);
      const std::int64_t t = now_ns();
      if (t <= last) continue;
      last = t;
      rosgraph_msgs::Clock m;
      m.clock.fromNSec(static_cast<std::uint64_t>(t));
      clock.publish(m);
      s.published.fetch_add(1);
    }
  });
}

ClockPublisher::~ClockPublisher() {
  impl_->running = false;
  if (impl_->thread.joinable()) impl_->thread.join();
}

std::uint64_t ClockPublisher::published() const { return impl_->published.load(); }

UseSimTime::UseSimTime(bool on) {
  had_ = ::ros::param::get("/use_sim_time", previous_);
  ::ros::param::set("/use_sim_time", on);
}

UseSimTime::~UseSimTime() {
  if (had_)
    ::ros::param::set("/use_sim_time", previous_);
  else
    ::ros::param::del("/use_sim_time");
}

}  // namespace vfix::ros_bridge
