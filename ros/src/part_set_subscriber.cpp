#include "vfix/ros/part_set_subscriber.hpp"

#include <ros/callback_queue.h>
#include <ros/ros.h>
#include <vfix_msgs/PartSet.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "conversions.hpp"
#include "vfix/constraints/triangle_mesh.hpp"

namespace vfix::ros_bridge {

void init_ros_node(const std::string& name, double wait_s) {
  if (!::ros::isInitialized()) {
    ::ros::init(std::map<std::string, std::string>{}, name, ::ros::init_options::NoSigintHandler);
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  while (!::ros::master::check()) {
    if (std::chrono::steady_clock::now() > end) {
      throw std::runtime_error("no ROS master answers at " + ::ros::master::getURI() +
                               " (start roscore, or set ROS_MASTER_URI)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

struct PartSetSubscriber::Impl {
  std::string base_frame;
  double max_age_s = 0.5;
  std::function<void(const constraints::PartSet&)> on_parts;
  std::function<double()> clock_s;
  ::ros::CallbackQueue queue;
  std::unique_ptr<::ros::NodeHandle> nh;
  ::ros::Subscriber subscriber;
  std::atomic<bool> running{true};
  std::thread thread;
  mutable std::mutex mutex;  // figures and error: the subscriber's thread and a reader's
  PartSetSubscriberFigures figures;
  std::string error;
  std::map<std::string, std::shared_ptr<const constraints::TriangleMesh>> meshes;

  std::shared_ptr<const constraints::TriangleMesh> mesh(const std::string& resource) {
    if (const auto it = meshes.find(resource); it != meshes.end()) return it->second;
    const std::string prefix = "file://";
    if (resource.rfind(prefix, 0) != 0)
      throw std::runtime_error("mesh_resource " + resource + ": expected file://PATH");
    auto loaded = std::make_shared<const constraints::TriangleMesh>(
        constraints::load_triangle_mesh(resource.substr(prefix.size())));
    meshes[resource] = loaded;
    return loaded;
  }

  void on_message(const vfix_msgs::PartSet::ConstPtr& m) {
    // The ROS clock: the system clock, or a bag's /clock under use_sim_time.
    const double age_s = (clock_s ? clock_s() : ::ros::Time::now().toSec()) - m->header.stamp.toSec();
    if (age_s > max_age_s) {
      std::lock_guard<std::mutex> lock(mutex);
      ++figures.stale;
      error = "a PartSet " + std::to_string(static_cast<int>(1000 * age_s)) + " ms old (more than " +
              std::to_string(static_cast<int>(1000 * max_age_s)) +
              " ms; on two machines: are their clocks synchronised?)";
      return;
    }
    std::string frame = m->header.frame_id;
    if (!frame.empty() && frame.front() == '/') frame.erase(0, 1);
    constraints::PartSet parts;
    parts.stamp_s = m->header.stamp.toSec();
    bool finite = true;
    for (int k = 0; k < 4; ++k) parts.table_plane_base[k] = m->table_plane[static_cast<std::size_t>(k)];
    try {
      for (const vfix_msgs::Part& in : m->parts) {
        constraints::Part p;
        p.track_id = in.track_id;
        p.class_name = in.class_name;
        p.p_base = Eigen::Vector3d(in.position.x, in.position.y, in.position.z);
        finite &= p.p_base.allFinite();
        if (in.has_pose) {
          geometry_msgs::Transform t;
          t.translation.x = in.pose.position.x;
          t.translation.y = in.pose.position.y;
          t.translation.z = in.pose.position.z;
          t.rotation = in.pose.orientation;
          p.T_base_part = to_isometry(t);
          finite &= p.T_base_part->matrix().allFinite();
          if (!in.mesh_resource.empty()) p.mesh = mesh(in.mesh_resource);
        }
        parts.parts.push_back(std::move(p));
      }
      finite &= parts.table_plane_base.allFinite();
      if (frame != base_frame || !finite) {
        std::lock_guard<std::mutex> lock(mutex);
        ++figures.refused;
        error = frame != base_frame ? "a PartSet in frame '" + frame + "', expected '" + base_frame + "'"
                                    : "a PartSet with a position that is not finite";
        return;
      }
      on_parts(parts);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex);
      error = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++figures.received;
    figures.ages_s.add(age_s);
  }
};

PartSetSubscriber::PartSetSubscriber(const std::string& topic, const std::string& base_frame, double max_age_s,
                                     std::function<void(const constraints::PartSet&)> on_parts, double master_wait_s,
                                     std::function<double()> clock_s)
    : impl_(std::make_unique<Impl>()) {
  init_ros_node("vfix_teleop", master_wait_s);
  Impl& s = *impl_;
  s.base_frame = base_frame;
  s.max_age_s = max_age_s;
  s.on_parts = std::move(on_parts);
  s.clock_s = std::move(clock_s);
  s.nh = std::make_unique<::ros::NodeHandle>();
  s.nh->setCallbackQueue(&s.queue);
  // A queue of one: the newest PartSet is what counts, an older one waiting is superseded.
  s.subscriber =
      s.nh->subscribe<vfix_msgs::PartSet>(topic, 1, &Impl::on_message, &s, ::ros::TransportHints().tcpNoDelay());
  s.thread = std::thread([&s] {
    while (s.running.load() && ::ros::ok()) s.queue.callAvailable(::ros::WallDuration(0.05));
  });
}

PartSetSubscriber::~PartSetSubscriber() {
  impl_->running = false;
  if (impl_->thread.joinable()) impl_->thread.join();
  impl_->subscriber.shutdown();
}

bool PartSetSubscriber::connected() const { return impl_->subscriber.getNumPublishers() > 0; }

PartSetSubscriberFigures PartSetSubscriber::figures() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->figures;
}

std::string PartSetSubscriber::last_error() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->error;
}

}  // namespace vfix::ros_bridge
