#include "vfix/ros/perception_node.hpp"

#include <diagnostic_msgs/DiagnosticArray.h>
#include <message_filters/subscriber.h>
#include <message_filters/time_synchronizer.h>
#include <ros/ros.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2/exceptions.h>
#include <tf2_ros/buffer.h>
#include <tf2_ros/transform_listener.h>
#include <boost/bind/bind.hpp>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "conversions.hpp"
#include "vfix/core/log_histogram.hpp"
#include "vfix/pipeline/part_pipeline.hpp"
#include "vfix/ros/part_publisher.hpp"

namespace vfix::ros_bridge {
namespace {

struct StereoMessages {
  sensor_msgs::Image::ConstPtr left, right;
  sensor_msgs::CameraInfo::ConstPtr left_info, right_info;
};

/// The newest synchronised pair, handed from roscpp's callback thread to the pipeline's. A pair
/// that is replaced before the pipeline took it is dropped.
class NewestPair {
 public:
  void put(StereoMessages m) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++received_;
      if (full_) ++dropped_;
      pair_ = std::move(m);
      full_ = true;
    }
    ready_.notify_one();
  }
  void on_pair(const sensor_msgs::Image::ConstPtr& left, const sensor_msgs::CameraInfo::ConstPtr& left_info,
               const sensor_msgs::Image::ConstPtr& right, const sensor_msgs::CameraInfo::ConstPtr& right_info) {
    put(StereoMessages{left, right, left_info, right_info});
  }
  bool take(StereoMessages* out, std::chrono::milliseconds wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (!ready_.wait_for(lock, wait, [&] { return full_; })) return false;
    *out = std::move(pair_);
    full_ = false;
    return true;
  }
  std::uint64_t received() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return received_;
  }
  std::uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return dropped_;
  }

 private:
  mutable std::mutex mutex_;
  std::condition_variable ready_;
  StereoMessages pair_;
  bool full_ = false;
  std::uint64_t received_ = 0, dropped_ = 0;
};

bool same_calibration(const sensor_msgs::CameraInfo& a, const sensor_msgs::CameraInfo& b) {
  return a.width == b.width && a.height == b.height && a.K == b.K && a.D == b.D && a.R == b.R && a.P == b.P;
}

}  // namespace

PerceptionNodeFigures run_perception_node(const PerceptionNodeOptions& options) {
  if (!::ros::isInitialized()) ::ros::init(std::map<std::string, std::string>{}, options.node_name);
  if (!::ros::master::check()) {
    for (int i = 0; i < 100 && !::ros::master::check(); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!::ros::master::check()) {
      throw std::runtime_error("perception-node: no ROS master answers at " + ::ros::master::getURI() +
                               " (start roscore, or set ROS_MASTER_URI)");
    }
  }
  ::ros::NodeHandle nh;
  const StereoTopics& t = options.topics;
  // Queues of one image: a pair the pipeline cannot take is replaced, not buffered.
  message_filters::Subscriber<sensor_msgs::Image> left(nh, t.left_image, 2), right(nh, t.right_image, 2);
  message_filters::Subscriber<sensor_msgs::CameraInfo> left_info(nh, t.left_info, 2), right_info(nh, t.right_info, 2);
  message_filters::TimeSynchronizer<sensor_msgs::Image, sensor_msgs::CameraInfo, sensor_msgs::Image,
                                    sensor_msgs::CameraInfo>
      sync(left, left_info, right, right_info, 4);
  NewestPair newest;
  namespace ph = boost::placeholders;
  sync.registerCallback(boost::bind(&NewestPair::on_pair, &newest, ph::_1, ph::_2, ph::_3, ph::_4));
  tf2_ros::Buffer tf;
  tf2_ros::TransformListener tf_listener(tf, nh);
  PartPublisher part_publisher(t.base_frame, options.detector);
  std::unique_ptr<constraints::FixtureSetBuilder> fixture_builder;
  if (options.task) fixture_builder = std::make_unique<constraints::FixtureSetBuilder>(*options.task);
  ::ros::Publisher diagnostics_pub = nh.advertise<diagnostic_msgs::DiagnosticArray>("/diagnostics", 4);
  ::ros::AsyncSpinner spinner(1);
  spinner.start();

  PerceptionNodeFigures figures;
  core::LogHistogram frame_s;  // the pipeline's time per pair: quantiles in fixed memory however long it runs
  const auto median_ms = [&] { return frame_s.count() == 0 ? 0.0 : 1000 * frame_s.quantile(0.5); };
  std::unique_ptr<pipeline::PartPipeline> parts_pipeline;
  sensor_msgs::CameraInfo calibrated_left, calibrated_right;
  perception::StereoCalibration calibration;
  const auto start = std::chrono::steady_clock::now();
  auto last_progress = start;
  std::cerr << "perception-node: waiting for " << t.left_image << " + " << t.right_image
            << " (with their CameraInfo) at " << ::ros::master::getURI() << "\n";
  while (::ros::ok()) {
    const auto now = std::chrono::steady_clock::now();
    if (options.duration_s > 0 && std::chrono::duration<double>(now - start).count() > options.duration_s) break;
    if (now - last_progress > std::chrono::seconds(5)) {
      last_progress = now;
      std::cerr << "perception-node: " << newest.received() << " pairs received, " << figures.pairs_processed
                << " processed, " << newest.dropped() << " dropped, " << figures.pairs_without_pose
                << " without a camera pose; median " << median_ms() << " ms per pair\n";
    }
    StereoMessages m;
    if (!newest.take(&m, std::chrono::milliseconds(100))) continue;
    const std::string where = "perception-node: " + t.left_image + " at " + stamp_text(m.left->header.stamp);
    if (!parts_pipeline || !same_calibration(*m.left_info, calibrated_left) ||
        !same_calibration(*m.right_info, calibrated_right)) {
      calibration.left = to_camera_info(*m.left_info, options.rectified, t.left_info);
      calibration.right = to_camera_info(*m.right_info, options.rectified, t.right_info);
      calibration.validate(t.left_info + ", " + t.right_info);
      calibrated_left = *m.left_info;
      calibrated_right = *m.right_info;
      parts_pipeline = std::make_unique<pipeline::PartPipeline>(calibration, options.detector);
    }
    std::string camera_frame =
        m.left_info->header.frame_id.empty() ? m.left->header.frame_id : m.left_info->header.frame_id;
    Eigen::Isometry3d T_base_camera;
    try {
      // The wait for the pose is on the wall clock: under /use_sim_time a session that holds its
      // clock while it waits for this very PartSet would otherwise hold the wait forever.
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.tf_timeout_s);
      while (!tf.canTransform(t.base_frame, camera_frame, m.left->header.stamp) &&
             std::chrono::steady_clock::now() < give_up && ::ros::ok())
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      T_base_camera = to_isometry(tf.lookupTransform(t.base_frame, camera_frame, m.left->header.stamp).transform);
    } catch (const tf2::TransformException& e) {
      ++figures.pairs_without_pose;
      ROS_WARN_THROTTLE(5.0, "%s: no pose of '%s' in '%s': %s", where.c_str(), camera_frame.c_str(),
                        t.base_frame.c_str(), e.what());
      continue;
    }
    const cv::Mat left_image = decode_image(*m.left, where, calibration.left.image_size);
    const cv::Mat right_image = decode_image(*m.right, where, calibration.right.image_size);
    const auto t0 = std::chrono::steady_clock::now();
    const constraints::PartSet& parts =
        parts_pipeline->process(m.left->header.stamp.toSec(), left_image, right_image, T_base_camera);
    const double pair_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    frame_s.add(pair_s);
    ++figures.pairs_processed;

    std_msgs::Header header;
    header.stamp = m.left->header.stamp;
    header.frame_id = t.base_frame;
    // The fields need the task's fixtures; a PartSet the task cannot build is still published.
    std::shared_ptr<const constraints::FixtureSet> fixtures;
    if (fixture_builder) {
      try {
        fixtures = fixture_builder->build(parts);
      } catch (const std::invalid_argument& e) {
        ROS_WARN_THROTTLE(5.0, "%s: no fields: %s", where.c_str(), e.what());
      }
    }
    part_publisher.publish(static_cast<std::int64_t>(header.stamp.toNSec()), parts, fixtures.get());
    if (options.publish_cloud) {
      part_publisher.publish_cloud(static_cast<std::int64_t>(header.stamp.toNSec()),
                                   parts_pipeline->last_result().cut_points_base);
    }
    diagnostic_msgs::DiagnosticArray diagnostics;
    diagnostics.header.stamp = ::ros::Time::now();
    diagnostic_msgs::DiagnosticStatus status;
    status.name = options.node_name + ": stereo pipeline";
    status.hardware_id = camera_frame;
    status.level =
        newest.dropped() > 0 ? diagnostic_msgs::DiagnosticStatus::WARN : diagnostic_msgs::DiagnosticStatus::OK;
    status.message = newest.dropped() > 0 ? "dropping pairs it cannot keep up with" : "keeping up";
    for (const auto& [key, value] : std::initializer_list<std::pair<const char*, std::string>>{
             {"frame_ms", std::to_string(1000 * pair_s)},
             {"frame_ms_median", std::to_string(median_ms())},
             {"pairs_received", std::to_string(newest.received())},
             {"pairs_processed", std::to_string(figures.pairs_processed)},
             {"pairs_dropped", std::to_string(newest.dropped())},
             {"pairs_without_pose", std::to_string(figures.pairs_without_pose)},
             {"parts", std::to_string(parts.parts.size())}}) {
      diagnostic_msgs::KeyValue kv;
      kv.key = key;
      kv.value = value;
      status.values.push_back(kv);
    }
    diagnostics.status.push_back(status);
    diagnostics_pub.publish(diagnostics);
  }
  spinner.stop();
  figures.pairs_received = newest.received();
  figures.pairs_dropped = newest.dropped();
  figures.frame_ms_median = median_ms();
  return figures;
}

}  // namespace vfix::ros_bridge
