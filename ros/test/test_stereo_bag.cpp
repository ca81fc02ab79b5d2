#include "vfix/ros/stereo_bag.hpp"

#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <tf2_msgs/TFMessage.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <string>

namespace vfix::ros_bridge {
namespace {

namespace fs = std::filesystem;

std::string temp_bag(const std::string& name) {
  return (fs::temp_directory_path() / ("vfix_test_" + name + ".bag")).string();
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

/// A small stereo bag written message by message, so each test can leave out or break one thing.
struct TinyBag {
  rosbag::Bag bag;
  static constexpr int kWidth = 64, kHeight = 48;
  explicit TinyBag(const std::string& path) { bag.open(path, rosbag::bagmode::Write); }

  static sensor_msgs::CameraInfo info(double stamp, double tx) {
    sensor_msgs::CameraInfo m;
    m.header.stamp = ::ros::Time(stamp);
    m.header.frame_id = "cam";
    m.width = kWidth;
    m.height = kHeight;
    m.distortion_model = "plumb_bob";
    m.D = {0, 0, 0, 0, 0};
    m.K = {50, 0, 32, 0, 50, 24, 0, 0, 1};
    m.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    m.P = {50, 0, 32, tx, 0, 50, 24, 0, 0, 0, 1, 0};
    return m;
  }
  void infos(double stamp) {
    bag.write("/stereo/left/camera_info", ::ros::Time(stamp), info(stamp, 0));
    bag.write("/stereo/right/camera_info", ::ros::Time(stamp), info(stamp, -3.0));  // 60 mm baseline
  }
  void image(const std::string& side, double stamp, const cv::Mat& pixels, const std::string& encoding) {
    std_msgs::Header h;
    h.stamp = ::ros::Time(stamp);
    h.frame_id = "cam";
    bag.write("/stereo/" + side + "/image_raw", ::ros::Time(stamp),
              *cv_bridge::CvImage(h, encoding, pixels).toImageMsg());
  }
  void pair(double stamp, int value = 100) {
    const cv::Mat grey(kHeight, kWidth, CV_8UC1, cv::Scalar(value));
    image("left", stamp, grey, "mono8");
    image("right", stamp, grey, "mono8");
  }
  void tf(double stamp, const std::string& parent, const std::string& child, double x, bool is_static = false) {
    tf2_msgs::TFMessage m;
    geometry_msgs::TransformStamped t;
    t.header.stamp = ::ros::Time(stamp);
    t.header.frame_id = parent;
    t.child_frame_id = child;
    t.transform.translation.x = x;
    t.transform.rotation.w = 1;
    m.transforms.push_back(t);
    bag.write(is_static ? "/tf_static" : "/tf", ::ros::Time(stamp), m);
  }
};

TEST(StereoBag, ADatasetWrittenAsABagReadsBackPixelForPixel) {
  perception::Dataset dataset = perception::load_dataset(std::string(VFIX_DATA_DIR) + "/datasets/table_a");
  dataset.frames.resize(2);
  DatasetBagOptions write;
  write.T_tool_camera.translation() = Eigen::Vector3d(0.02, -0.05, 0.1);
  write.T_tool_camera.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const std::string path = temp_bag("round_trip");
  write_dataset_bag(dataset, path, write);

  StereoBagReader reader(path, StereoBagOptions{});
  EXPECT_TRUE(reader.has_camera_poses());
  EXPECT_EQ(reader.camera_frame(), "left_camera_optical_frame");
  EXPECT_EQ(reader.left_image_count(), 2u);
  EXPECT_EQ(reader.calibration().left.P, dataset.calibration.left.P);
  EXPECT_EQ(reader.calibration().right.K, dataset.calibration.right.K);
  EXPECT_DOUBLE_EQ(reader.calibration().baseline_m(), dataset.calibration.baseline_m());
  BagStereoFrame frame;
  for (const auto& expected : dataset.frames) {
    ASSERT_TRUE(reader.next(&frame));
    EXPECT_NEAR(frame.stamp_s, 1.0 + expected.stamp_s, 1e-9);
    const cv::Mat left = perception::read_image(expected.left_path, cv::IMREAD_UNCHANGED);
    const cv::Mat right = perception::read_image(expected.right_path, cv::IMREAD_UNCHANGED);
    ASSERT_EQ(frame.left.type(), left.type());
    EXPECT_EQ(cv::norm(frame.left, left, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(frame.right, right, cv::NORM_INF), 0.0);
    ASSERT_TRUE(frame.T_base_camera.has_value());
    // Through base -> tool (moving) -> camera (static), back to the folder's camera pose.
    EXPECT_LT((frame.T_base_camera->translation() - expected.T_base_camera->translation()).norm(), 1e-9);
    EXPECT_LT((frame.T_base_camera->linear() - expected.T_base_camera->linear()).norm(), 1e-9);
  }
  EXPECT_EQ(frame.stamp_text, "1.100000000");
  EXPECT_FALSE(reader.next(&frame));
  EXPECT_EQ(reader.unpaired_images(), 0u);
}

TEST(StereoBag, AMissingTopicIsNamedWithTheTopicsTheBagHas) {
  const std::string path = temp_bag("missing_topic");
  {
    TinyBag b(path);
    b.infos(1.0);
    b.pair(1.0);
  }
  StereoBagOptions options;
  options.topics.left_image = "/cam/left";
  const std::string e = error_of([&] { StereoBagReader reader(path, options); });
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("no topic /cam/left"), std::string::npos) << e;
  EXPECT_NE(e.find("/stereo/left/image_raw [sensor_msgs/Image]"), std::string::npos) << e;
  EXPECT_NE(e.find("--left-image"), std::string::npos) << e;

  options = StereoBagOptions{};
  options.topics.right_info = "/stereo/left/image_raw";  // a topic of the wrong type
  const std::string wrong_type = error_of([&] { StereoBagReader reader(path, options); });
  EXPECT_NE(wrong_type.find("is sensor_msgs/Image, expected sensor_msgs/CameraInfo"), std::string::npos) << wrong_type;
}

TEST(StereoBag, ImagesWithoutCalibrationAreRefused) {
  const std::string path = temp_bag("no_info");
  {
    TinyBag b(path);
    b.pair(1.0);
  }
  const std::string e = error_of([&] { StereoBagReader reader(path, StereoBagOptions{}); });
  EXPECT_NE(e.find("images without calibration"), std::string::npos) << e;
  EXPECT_NE(e.find("/stereo/left/camera_info"), std::string::npos) << e;
}

TEST(StereoBag, NotABagIsNamed) {
  const std::string path = temp_bag("not_a_bag");
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("stamp,left,right\n", f);
    std::fclose(f);
  }
  const std::string e = error_of([&] { StereoBagReader reader(path, StereoBagOptions{}); });
  EXPECT_NE(e.find(path + ": at byte 0: not a ROS 1 bag of format 2.0"), std::string::npos) << e;
}

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// librosbag trusts a file's lengths, sizes and offsets: vfix checks them first, and a bag that
// breaks one is refused with the byte offset before librosbag reads it.
TEST(StereoBag, ABrokenStructureIsRefusedBeforeLibrosbagReadsIt) {
  const std::string good = temp_bag("structure");
  {
    TinyBag b(good);
    b.infos(1.0);
    b.pair(1.0);
    b.pair(1.1);
  }
  EXPECT_NO_THROW(check_bag_file(good));
  const std::string bytes = read_bytes(good), bad = temp_bag("structure_bad");
  // Cut anywhere after the magic: some length then runs past the end.
  for (const std::size_t keep : {std::size_t{20}, bytes.size() / 3, bytes.size() / 2, bytes.size() - 3}) {
    write_bytes(bad, bytes.substr(0, keep));
    const std::string e = error_of([&] { StereoBagReader reader(bad, StereoBagOptions{}); });
    EXPECT_NE(e.find(bad + ": at byte "), std::string::npos) << keep << ": " << e;
    EXPECT_NE(e.find("librosbag is not asked to read it"), std::string::npos) << e;
  }
  // An index entry that points into the middle of a message: librosbag would read a header there.
  // Walk the records (<header_len><header><data_len><data>) to the first index record (op 0x04).
  std::size_t at = 13, index_data = 0;
  const auto u32_at = [&](std::size_t p) {
    std::uint32_t v = 0;
    std::memcpy(&v, bytes.data() + p, 4);
    return v;
  };
  while (at + 4 <= bytes.size() && index_data == 0) {
    const std::uint32_t header_len = u32_at(at);
    const std::string header = bytes.substr(at + 4, header_len);
    const std::size_t data_at = at + 4 + header_len + 4;
    if (header.find(std::string("op=\x04", 4)) != std::string::npos) index_data = data_at;
    at = data_at + u32_at(at + 4 + header_len);
  }
  ASSERT_GT(index_data, 0u) << "an index record";
  std::string shifted = bytes;
  std::uint32_t offset = 0;  // the first entry: time (8 bytes), then the offset in its chunk
  std::memcpy(&offset, shifted.data() + index_data + 8, 4);
  offset += 3;
  std::memcpy(shifted.data() + index_data + 8, &offset, 4);
  write_bytes(bad, shifted);
  const std::string e = error_of([&] { check_bag_file(bad); });
  EXPECT_NE(e.find("an index entry at " + std::to_string(offset) + " where its chunk holds no message"),
            std::string::npos)
      << e;
}

TEST(StereoBag, PairsByHeaderStampAndCountsImagesWithoutPartner) {
  const std::string path = temp_bag("pairing");
  {
    TinyBag b(path);
    b.infos(1.0);
    const cv::Mat grey(TinyBag::kHeight, TinyBag::kWidth, CV_8UC1, cv::Scalar(7));
    b.image("left", 1.0, grey * 1, "mono8");
    b.image("right", 1.0, grey * 1, "mono8");
    // The right image of 1.1 recorded before the left; the right of 1.2 missing.
    b.image("right", 1.1, grey * 2, "mono8");
    b.image("left", 1.1, grey * 2, "mono8");
    b.image("left", 1.2, grey * 3, "mono8");
    b.image("left", 1.3, grey * 4, "mono8");
    b.image("right", 1.3, grey * 4, "mono8");
  }
  StereoBagReader reader(path, StereoBagOptions{});
  EXPECT_FALSE(reader.has_camera_poses());
  BagStereoFrame f;
  std::vector<double> stamps;
  while (reader.next(&f)) {
    stamps.push_back(f.stamp_s);
    EXPECT_EQ(f.left.at<std::uint8_t>(0, 0), f.right.at<std::uint8_t>(0, 0));  // partners from the same instant
    EXPECT_FALSE(f.T_base_camera.has_value());
  }
  ASSERT_EQ(stamps.size(), 3u);
  EXPECT_NEAR(stamps[0], 1.0, 1e-9);
  EXPECT_NEAR(stamps[1], 1.1, 1e-9);
  EXPECT_NEAR(stamps[2], 1.3, 1e-9);
  EXPECT_EQ(reader.unpaired_images(), 1u);
}

TEST(StereoBag, ColourAndBayerEncodingsBecomeBgrAndMonoStaysGrey) {
  const std::string path = temp_bag("encodings");
  {
    TinyBag b(path);
    b.infos(1.0);
    const cv::Mat rgb(TinyBag::kHeight, TinyBag::kWidth, CV_8UC3, cv::Scalar(200, 10, 30));  // R, G, B
    const cv::Mat bayer(TinyBag::kHeight, TinyBag::kWidth, CV_8UC1, cv::Scalar(90));
    b.image("left", 1.0, rgb, "rgb8");
    b.image("right", 1.0, bayer, "bayer_rggb8");
    b.pair(1.1);
  }
  StereoBagReader reader(path, StereoBagOptions{});
  BagStereoFrame f;
  ASSERT_TRUE(reader.next(&f));
  ASSERT_EQ(f.left.type(), CV_8UC3);
  EXPECT_EQ(f.left.at<cv::Vec3b>(10, 10), cv::Vec3b(30, 10, 200));
  ASSERT_EQ(f.right.type(), CV_8UC3);
  EXPECT_EQ(f.right.at<cv::Vec3b>(10, 10), cv::Vec3b(90, 90, 90));  // a flat Bayer mosaic is grey
  ASSERT_TRUE(reader.next(&f));
  EXPECT_EQ(f.left.type(), CV_8UC1);
}

TEST(StereoBag, AnUnknownEncodingOrAWrongSizeIsAnErrorNamingTheMessage) {
  const std::string path = temp_bag("bad_image");
  {
    TinyBag b(path);
    b.infos(1.0);
    const cv::Mat small(TinyBag::kHeight / 2, TinyBag::kWidth, CV_8UC1, cv::Scalar(1));
    b.image("left", 1.0, small, "mono8");
    b.image("right", 1.0, small, "mono8");
    const cv::Mat depth(TinyBag::kHeight, TinyBag::kWidth, CV_32FC1, cv::Scalar(1));
    b.image("left", 1.1, depth, "32FC1");
    b.image("right", 1.1, depth, "32FC1");
  }
  StereoBagReader reader(path, StereoBagOptions{});
  BagStereoFrame f;
  const std::string size = error_of([&] { reader.next(&f); });
  EXPECT_NE(size.find("/stereo/left/image_raw, message stamped 1.000000000: image is 64x24, its CameraInfo says 64x48"),
            std::string::npos)
      << size;
  const std::string encoding = error_of([&] { reader.next(&f); });
  EXPECT_NE(encoding.find("stamped 1.100000000: encoding '32FC1'"), std::string::npos) << encoding;
}

TEST(StereoBag, ATfGapIsReportedAndAWiderAllowanceAcceptsIt) {
  const std::string path = temp_bag("tf_gap");
  {
    TinyBag b(path);
    b.infos(1.0);
    b.tf(1.0, "tool0", "cam", 0.0, true);
    b.tf(1.0, "base_link", "tool0", 0.0);
    b.tf(1.3, "base_link", "tool0", 0.3);
    for (double t : {1.0, 1.1, 1.2, 1.3}) b.pair(t);
  }
  {
    StereoBagReader reader(path, StereoBagOptions{});
    BagStereoFrame f;
    ASSERT_TRUE(reader.next(&f));
    const std::string e = error_of([&] { reader.next(&f); });
    EXPECT_NE(e.find("tf gap: the transform of 'tool0' has none between 1.000000000 and 1.300000000"),
              std::string::npos)
        << e;
    EXPECT_NE(e.find("--max-tf-gap"), std::string::npos) << e;
  }
  StereoBagOptions wide;
  wide.max_tf_gap_s = 0.5;
  StereoBagReader reader(path, wide);
  BagStereoFrame f;
  std::vector<double> x;
  while (reader.next(&f)) x.push_back(f.T_base_camera->translation().x());
  ASSERT_EQ(x.size(), 4u);
  EXPECT_NEAR(x[1], 0.1, 1e-9);  // interpolated along the moving link
  EXPECT_NEAR(x[3], 0.3, 1e-9);
}

TEST(StereoBag, TfThatDoesNotReachTheCameraNamesBothFrames) {
  const std::string path = temp_bag("tf_disconnected");
  {
    TinyBag b(path);
    b.infos(1.0);
    b.tf(1.0, "base_link", "tool0", 0.0);
    b.pair(1.0);
  }
  const std::string e = error_of([&] { StereoBagReader reader(path, StereoBagOptions{}); });
  EXPECT_NE(e.find("tf does not connect the base frame 'base_link' (--base-frame) to the camera frame 'cam'"),
            std::string::npos)
      << e;
}

TEST(StereoBag, RectifiedImagesTakeTheProjectionAsTheirCameraMatrix) {
  const std::string path = temp_bag("rectified");
  {
    TinyBag b(path);
    sensor_msgs::CameraInfo left = TinyBag::info(1.0, 0), right = TinyBag::info(1.0, -3.0);
    for (auto* m : {&left, &right}) {
      m->K = {52, 0, 30, 0, 53, 25, 0, 0, 1};  // the raw camera's
      m->D = {-0.2, 0.05, 0, 0, 0};
      m->R = {0.999, -0.0447, 0, 0.0447, 0.999, 0, 0, 0, 1};
    }
    b.bag.write("/stereo/left/camera_info", ::ros::Time(1.0), left);
    b.bag.write("/stereo/right/camera_info", ::ros::Time(1.0), right);
    b.pair(1.0);
  }
  StereoBagReader raw(path, StereoBagOptions{});
  EXPECT_FALSE(raw.calibration().already_rectified());
  StereoBagOptions options;
  options.rectified = true;
  StereoBagReader rectified(path, options);
  EXPECT_TRUE(rectified.calibration().already_rectified());
  EXPECT_EQ(rectified.calibration().left.K, cv::Matx33d(50, 0, 32, 0, 50, 24, 0, 0, 1));
}

}  // namespace
}  // namespace vfix::ros_bridge
