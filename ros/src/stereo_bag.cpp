#include "vfix/ros/stereo_bag.hpp"

#include <cv_bridge/cv_bridge.h>
#include <geometry_msgs/TransformStamped.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/query.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>
#include <boost/make_shared.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "conversions.hpp"

namespace vfix::ros_bridge {
namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCameraInfoType = "sensor_msgs/CameraInfo";
// A pair's partner normally follows within a message or two; this many unmatched images on one
// side mean the other camera's image for them is not in the bag.
constexpr std::size_t kMaxPendingPerSide = 16;

}  // namespace

struct StereoBagReader::Impl {
  std::string path;
  StereoBagOptions options;
  rosbag::Bag bag;
  std::unique_ptr<rosbag::View> images;
  rosbag::View::iterator at;
  perception::StereoCalibration calibration;
  std::string camera_frame;
  bool has_tf = false;
  std::unique_ptr<tf2::BufferCore> tf;
  std::map<std::string, std::vector<::ros::Time>> moving_link_stamps;  ///< child frame -> sorted stamps
  std::size_t left_count = 0, unpaired = 0;
  std::deque<sensor_msgs::Image::ConstPtr> pending_left, pending_right;

  std::string where(const std::string& topic) const { return path + ", topic " + topic; }
  std::string where(const std::string& topic, const ::ros::Time& t) const {
    return where(topic) + ", message stamped " + stamp_text(t);
  }

  cv::Mat decode(const sensor_msgs::Image& m, const std::string& topic, const cv::Size& expected) const {
    return decode_image(m, where(topic, m.header.stamp), expected);
  }

  /// The moving links between base and camera must have transforms on both sides of `t` no
  /// further apart than max_tf_gap_s: tf2 interpolates across any interval, however long.
  void check_tf_gap(const ::ros::Time& t) const {
    std::vector<std::string> chain;
    tf->_chainAsVector(options.topics.base_frame, t, camera_frame, t, options.topics.base_frame, chain);
    for (const auto& frame : chain) {
      const auto it = moving_link_stamps.find(frame);
      if (it == moving_link_stamps.end()) continue;
      const auto& stamps = it->second;
      const auto after = std::lower_bound(stamps.begin(), stamps.end(), t);
      if (after == stamps.end() || *after == t || after == stamps.begin()) continue;  // tf2 has judged these
      const double gap = (*after - *(after - 1)).toSec();
      if (gap > options.max_tf_gap_s) {
        throw std::runtime_error(path + ": tf gap: the transform of '" + frame + "' has none between " +
                                 stamp_text(*(after - 1)) + " and " + stamp_text(*after) + " s (" +
                                 std::to_string(gap) + " s), and the images stamped " + stamp_text(t) +
                                 " need it; allowed: " + std::to_string(options.max_tf_gap_s) + " s (--max-tf-gap)");
      }
    }
  }

  BagStereoFrame make_frame(const sensor_msgs::Image& left, const sensor_msgs::Image& right) const {
    BagStereoFrame f;
    f.stamp_s = left.header.stamp.toSec();
    f.stamp_text = stamp_text(left.header.stamp);
    f.left = decode(left, options.topics.left_image, calibration.left.image_size);
    f.right = decode(right, options.topics.right_image, calibration.right.image_size);
    if (has_tf) {
      check_tf_gap(left.header.stamp);
      try {
        f.T_base_camera =
            to_isometry(tf->lookupTransform(options.topics.base_frame, camera_frame, left.header.stamp).transform);
      } catch (const tf2::TransformException& e) {
        throw std::runtime_error(where(options.topics.left_image, left.header.stamp) + ": no pose of '" + camera_frame +
                                 "' in '" + options.topics.base_frame + "' from tf: " + e.what());
      }
    }
    return f;
  }
};

StereoBagReader::StereoBagReader(const std::string& bag_path, const StereoBagOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.path = bag_path;
  s.options = options;
  if (!(options.max_tf_gap_s > 0)) throw std::invalid_argument(bag_path + ": the largest tf gap must be positive");
  check_bag_file(bag_path);
  try {
    s.bag.open(bag_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(bag_path + ": not a readable ROS 1 bag: " + e.what());
  }
  std::map<std::string, std::string> type_of;
  std::string listing;
  {
    rosbag::View all(s.bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections()) type_of[c->topic] = c->datatype;
    for (const auto& [topic, type] : type_of) listing += (listing.empty() ? "" : ", ") + topic + " [" + type + "]";
  }
  if (listing.empty()) listing = "none";
  const StereoTopics& t = options.topics;
  auto require = [&](const std::string& topic, const char* type, const std::string& role, const char* option) {
    const auto it = type_of.find(topic);
    if (it == type_of.end()) {
      throw std::runtime_error(bag_path + ": " + role + ": no topic " + topic + " (the bag has: " + listing +
                               "); name another with " + option);
    }
    if (it->second != type) {
      throw std::runtime_error(s.where(topic) + " is " + it->second + ", expected " + type);
    }
  };
  require(t.left_image, kImageType, "left images", "--left-image");
  require(t.right_image, kImageType, "right images", "--right-image");
  require(t.left_info, kCameraInfoType, "images without calibration", "--left-info");
  require(t.right_info, kCameraInfoType, "images without calibration", "--right-info");

  auto first_info = [&](const std::string& topic) {
    rosbag::View view(s.bag, rosbag::TopicQuery(topic));
    for (const rosbag::MessageInstance& m : view) {
      if (const auto info = m.instantiate<sensor_msgs::CameraInfo>()) return info;
    }
    throw std::runtime_error(s.where(topic) + ": no readable sensor_msgs/CameraInfo message");
  };
  const auto left_info = first_info(t.left_info), right_info = first_info(t.right_info);
  s.calibration.left = to_camera_info(*left_info, options.rectified, s.where(t.left_info));
  s.calibration.right = to_camera_info(*right_info, options.rectified, s.where(t.right_info));
  s.calibration.validate(bag_path + " (" + t.left_info + ", " + t.right_info + ")");
  s.camera_frame = left_info->header.frame_id;
  {
    rosbag::View left_view(s.bag, rosbag::TopicQuery(t.left_image));
    s.left_count = left_view.size();
    if (s.camera_frame.empty()) {
      for (const rosbag::MessageInstance& m : left_view) {
        if (const auto image = m.instantiate<sensor_msgs::Image>()) s.camera_frame = image->header.frame_id;
        break;
      }
    }
  }
  if (!s.camera_frame.empty() && s.camera_frame.front() == '/') s.camera_frame.erase(0, 1);  // tf2 frames have no '/'

  std::vector<std::string> tf_topics;
  for (const char* topic : {"/tf", "/tf_static"})
    if (type_of.count(topic)) tf_topics.push_back(topic);
  if (!tf_topics.empty()) {
    rosbag::View tf_view(s.bag, rosbag::TopicQuery(tf_topics));
    // Every transform of the recording stays available: the cache spans the whole bag.
    const double span_s = (tf_view.getEndTime() - tf_view.getBeginTime()).toSec();
    s.tf = std::make_unique<tf2::BufferCore>(::ros::Duration(span_s + 10.0));
    for (const rosbag::MessageInstance& m : tf_view) {
      const auto message = m.instantiate<tf2_msgs::TFMessage>();
      if (!message)
        throw std::runtime_error(s.where(m.getTopic()) + " is " + m.getDataType() + ", expected tf2_msgs/TFMessage");
      const bool is_static = m.getTopic() == "/tf_static";
      for (const auto& transform : message->transforms) {
        if (!s.tf->setTransform(transform, "bag", is_static)) {
          throw std::runtime_error(s.where(m.getTopic(), transform.header.stamp) + ": tf rejected the transform '" +
                                   transform.header.frame_id + "' -> '" + transform.child_frame_id + "'");
        }
        s.has_tf = true;
        if (!is_static) {
          std::string child = transform.child_frame_id;
          if (!child.empty() && child.front() == '/') child.erase(0, 1);
          s.moving_link_stamps[child].push_back(transform.header.stamp);
        }
      }
    }
    for (auto& [frame, stamps] : s.moving_link_stamps) std::sort(stamps.begin(), stamps.end());
  }
  if (s.has_tf) {
    if (s.camera_frame.empty()) {
      throw std::runtime_error(s.where(t.left_info) +
                               ": neither the CameraInfo nor the images name their frame "
                               "(header.frame_id), so tf cannot place the camera");
    }
    std::string error;
    if (!s.tf->canTransform(t.base_frame, s.camera_frame, ::ros::Time(0), &error)) {
      throw std::runtime_error(bag_path + ": tf does not connect the base frame '" + t.base_frame +
                               "' (--base-frame) to the camera frame '" + s.camera_frame + "': " + error +
                               "; frames in the bag:\n" + s.tf->allFramesAsString());
    }
  }
  s.images =
      std::make_unique<rosbag::View>(s.bag, rosbag::TopicQuery(std::vector<std::string>{t.left_image, t.right_image}));
  s.at = s.images->begin();
}

StereoBagReader::~StereoBagReader() = default;

const perception::StereoCalibration& StereoBagReader::calibration() const { return impl_->calibration; }
const std::string& StereoBagReader::camera_frame() const { return impl_->camera_frame; }
bool StereoBagReader::has_camera_poses() const { return impl_->has_tf; }
std::size_t StereoBagReader::left_image_count() const { return impl_->left_count; }
std::size_t StereoBagReader::unpaired_images() const { return impl_->unpaired; }

bool StereoBagReader::next(BagStereoFrame* frame) {
  Impl& s = *impl_;
  while (s.at != s.images->end()) {
    const rosbag::MessageInstance& m = *s.at;
    const auto image = m.instantiate<sensor_msgs::Image>();
    const bool is_left = m.getTopic() == s.options.topics.left_image;
    ++s.at;
    if (!image) throw std::runtime_error(s.where(m.getTopic()) + ": a message that is not a sensor_msgs/Image");
    auto& partners = is_left ? s.pending_right : s.pending_left;
    const auto match = std::find_if(partners.begin(), partners.end(),
                                    [&](const auto& p) { return p->header.stamp == image->header.stamp; });
    if (match != partners.end()) {
      const sensor_msgs::Image::ConstPtr partner = *match;
      partners.erase(match);
      *frame = is_left ? s.make_frame(*image, *partner) : s.make_frame(*partner, *image);
      return true;
    }
    auto& mine = is_left ? s.pending_left : s.pending_right;
    mine.push_back(image);
    if (mine.size() > kMaxPendingPerSide) {
      mine.pop_front();
      ++s.unpaired;
    }
  }
  s.unpaired += s.pending_left.size() + s.pending_right.size();
  s.pending_left.clear();
  s.pending_right.clear();
  return false;
}

void write_dataset_bag(const perception::Dataset& dataset, const std::string& bag_path,
                       const DatasetBagOptions& options) {
  rosbag::Bag bag;
  try {
    bag.open(bag_path, rosbag::bagmode::Write);
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(bag_path + ": cannot write a bag: " + e.what());
  }
  const StereoTopics& t = options.topics;
  bool wrote_static = false;
  std::uint32_t seq = 0;
  for (const auto& frame : dataset.frames) {
    const double stamp = options.stamp_offset_s + frame.stamp_s;
    if (!(stamp > 0) || !std::isfinite(stamp)) {
      throw std::runtime_error(bag_path + ": frame stamped " + std::to_string(frame.stamp_s) +
                               " s would have the ROS time " + std::to_string(stamp) + " (must be positive)");
    }
    const ::ros::Time time(stamp);
    std_msgs::Header header;
    header.seq = seq++;
    header.stamp = time;
    header.frame_id = options.camera_frame;
    if (frame.T_base_camera) {
      if (!wrote_static) {
        tf2_msgs::TFMessage statics;
        geometry_msgs::TransformStamped hand_eye;
        hand_eye.header.stamp = time;
        hand_eye.header.frame_id = options.tool_frame;
        hand_eye.child_frame_id = options.camera_frame;
        hand_eye.transform = to_transform(options.T_tool_camera);
        statics.transforms.push_back(hand_eye);
        // Latched, as a recorder stores /tf_static: rosbag play then keeps it for late subscribers.
        auto connection = boost::make_shared<::ros::M_string>();
        (*connection)["type"] = ::ros::message_traits::datatype(statics);
        (*connection)["md5sum"] = ::ros::message_traits::md5sum(statics);
        (*connection)["message_definition"] = ::ros::message_traits::definition(statics);
        (*connection)["callerid"] = "/vfix";
        (*connection)["latching"] = "1";
        bag.write("/tf_static", time, statics, connection);
        wrote_static = true;
      }
      tf2_msgs::TFMessage moving;
      geometry_msgs::TransformStamped base_tool;
      base_tool.header.stamp = time;
      base_tool.header.frame_id = t.base_frame;
      base_tool.child_frame_id = options.tool_frame;
      base_tool.transform = to_transform(*frame.T_base_camera * options.T_tool_camera.inverse());
      moving.transforms.push_back(base_tool);
      bag.write("/tf", time, moving);
    }
    // Both cameras in the left optical frame, the baseline in the right P's Tx: the ROS stereo
    // convention (image_geometry's StereoCameraModel requires it).
    for (const auto& [image_topic, info_topic, path, camera] :
         {std::tuple{t.left_image, t.left_info, frame.left_path, &dataset.calibration.left},
          std::tuple{t.right_image, t.right_info, frame.right_path, &dataset.calibration.right}}) {
      const cv::Mat image = perception::read_image(path, cv::IMREAD_UNCHANGED);
      if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
        throw std::runtime_error(path + ": expected an 8-bit grey or BGR image for the bag");
      }
      sensor_msgs::CameraInfo info = to_camera_info_msg(*camera);
      info.header = header;
      bag.write(info_topic, time, info);
      const cv_bridge::CvImage converted(header, image.channels() == 1 ? "mono8" : "bgr8", image);
      bag.write(image_topic, time, *converted.toImageMsg());
    }
  }
  bag.close();
}

}  // namespace vfix::ros_bridge
