// The camera side as a ROS node, as a user runs it: roscore, `rosbag play` of a rendered bag,
// `vfix perception-node`, and what arrives on /vfix/parts and /vfix/markers (read here with
// roscpp and with `rostopic echo`).
#include <cv_bridge/cv_bridge.h>
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <rosgraph_msgs/Clock.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2_msgs/TFMessage.h>
#include <tf2_ros/transform_broadcaster.h>
#include <tf2_ros/transform_listener.h>
#include <vfix_msgs/PartSet.h>
#include <vfix_msgs/SessionState.h>
#include <visualization_msgs/MarkerArray.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "conversions.hpp"  // the ros module's own, from ros/src
#include "netns_link.hpp"
#include "ros_processes.hpp"
#include "vfix/perception/dataset.hpp"

namespace {

namespace fs = std::filesystem;
using vfix::test::Process;
using vfix::test::run_vfix;

struct Row {
  double stamp = 0;
  std::string class_name;
  double x = 0, y = 0, z = 0;
};

std::vector<Row> read_parts(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    Row r;
    std::string field, id;
    std::getline(s, field, ',');
    r.stamp = std::stod(field);
    std::getline(s, id, ',');
    std::getline(s, r.class_name, ',');
    for (double* v : {&r.x, &r.y, &r.z}) {
      std::getline(s, field, ',');
      *v = std::stod(field);
    }
    rows.push_back(r);
  }
  return rows;
}

/// One master for the whole test program (a process is one ROS node: ros::init runs once).
const vfix::test::TestMaster& master() {
  static const vfix::test::TestMaster m(fs::temp_directory_path() / "vfix_ros_tests");
  static const bool initialised = [] {
    ros::init(std::map<std::string, std::string>{}, "vfix_test_listener", ros::init_options::NoSigintHandler);
    for (int i = 0; i < 150 && !ros::master::check(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    return true;
  }();
  (void)initialised;
  return m;
}

TEST(PerceptionNode, ABagPlayedToTheNodeGivesTheFolderDetectionsOnItsTopics) {
  const fs::path dir = fs::temp_directory_path() / "vfix_ros_node";
  fs::remove_all(dir);
  const fs::path data = dir / "sequence", bag = dir / "sequence.bag";
  const auto render = run_vfix("render-dataset --out " + data.string() + " --frames 4 --seed 4 --bag " + bag.string());
  ASSERT_EQ(render.status, 0) << render.out;
  const auto detect = run_vfix("detect " + data.string() + " --no-images --out " + (dir / "detect").string());
  ASSERT_EQ(detect.status, 0) << detect.out;
  const std::vector<Row> folder = read_parts(dir / "detect" / "parts.csv");
  ASSERT_FALSE(folder.empty());

  const vfix::test::TestMaster& ros_master = master();
  ASSERT_TRUE(ros::master::check()) << "roscore did not answer at " << ros_master.uri() << ":\n" << ros_master.log();

  std::mutex mutex;
  std::vector<vfix_msgs::PartSet> part_sets;
  std::vector<visualization_msgs::MarkerArray> marker_arrays;
  ros::NodeHandle nh;
  const ros::Subscriber parts_sub = nh.subscribe<vfix_msgs::PartSet>(
      "/vfix/parts", 10, boost::function<void(const vfix_msgs::PartSet::ConstPtr&)>([&](const auto& m) {
        std::lock_guard<std::mutex> lock(mutex);
        part_sets.push_back(*m);
      }));
  const ros::Subscriber markers_sub = nh.subscribe<visualization_msgs::MarkerArray>(
      "/vfix/markers", 10, boost::function<void(const visualization_msgs::MarkerArray::ConstPtr&)>([&](const auto& m) {
        std::lock_guard<std::mutex> lock(mutex);
        marker_arrays.push_back(*m);
      }));
  ros::AsyncSpinner spinner(1);
  spinner.start();

  Process node({VFIX_BINARY, "perception-node", "--duration", "60"}, (dir / "node.log").string());
  Process echo({"rostopic", "echo", "-n", "1", "/vfix/markers"}, (dir / "echo.log").string());
  // The PartSet decoded by rostopic with the Python module the build generates.
  setenv("PYTHONPATH", VFIX_MSGS_PYTHON, 1);
  Process echo_parts({"rostopic", "echo", "-n", "2", "/vfix/parts"}, (dir / "echo_parts.log").string());
  // Slow enough that the node, at a few hundred ms per 1292x964 pair here, takes every pair.
  Process play({"rosbag", "play", "-d", "3", "-r", "0.2", bag.string()}, (dir / "play.log").string());
  EXPECT_EQ(play.wait(60.0), 0) << play.output();
  for (int i = 0; i < 100; ++i) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (part_sets.size() >= 4) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(echo.wait(10.0), 0) << echo.output();
  EXPECT_EQ(echo_parts.wait(10.0), 0) << echo_parts.output();
  EXPECT_EQ(node.stop(), 0) << node.output();
  spinner.stop();

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_GE(part_sets.size(), 2u) << node.output();
  std::size_t compared = 0;
  for (const auto& set : part_sets) {
    EXPECT_EQ(set.header.frame_id, "base_link");
    const double folder_stamp = set.header.stamp.toSec() - 1.0;  // the bag's stamps are the folder's plus 1 s
    EXPECT_NEAR(folder_stamp * 10, std::round(folder_stamp * 10), 1e-6) << "a stamp that no frame has";
    for (const auto& part : set.parts) {
      // The same pixels and camera pose as the folder's frame: the part is where detect put it.
      double nearest = 1e9;
      for (const Row& r : folder)
        if (std::abs(r.stamp - folder_stamp) < 1e-6 && r.class_name == part.class_name)
          nearest = std::min(nearest, std::hypot(r.x - part.position.x, r.y - part.position.y, r.z - part.position.z));
      EXPECT_LT(nearest, 0.002) << part.class_name << " " << part.track_id << " at " << folder_stamp;
      ++compared;
    }
  }
  EXPECT_GT(compared, 0u) << "no confirmed part to compare";
  // One ADD marker per part of the PartSet of the same stamp, ns = class, id = track id.
  ASSERT_FALSE(marker_arrays.empty());
  for (const auto& array : marker_arrays) {
    for (const auto& set : part_sets) {
      if (set.header.stamp != (array.markers.empty() ? ros::Time() : array.markers.front().header.stamp)) continue;
      for (const auto& part : set.parts) {
        bool found = false;
        for (const auto& m : array.markers)
          found |= m.action == visualization_msgs::Marker::ADD && m.ns == part.class_name && m.id == part.track_id &&
                   m.header.frame_id == "base_link" && std::abs(m.pose.position.x - part.position.x) < 1e-9;
        EXPECT_TRUE(found) << part.class_name << " " << part.track_id;
      }
    }
  }
  const std::string echoed = echo.output();
  EXPECT_NE(echoed.find("frame_id: \"base_link\""), std::string::npos) << echoed;
  EXPECT_NE(echoed.find("ns: \"bolt\""), std::string::npos) << echoed;
  EXPECT_NE(node.output().find("0 dropped"), std::string::npos) << node.output();
  const std::string parts_echoed = echo_parts.output();
  EXPECT_NE(parts_echoed.find("class_name: \"fixture\""), std::string::npos) << parts_echoed;
  EXPECT_NE(parts_echoed.find("table_plane: ["), std::string::npos) << parts_echoed;
}

/// A stereo camera on ROS: a recorded sequence published at 10 Hz, stamped now, with the
/// camera's pose on /tf at the same stamp (as an eye-in-hand driver and the arm's tf would).
class TestCamera {
 public:
  explicit TestCamera(const vfix::perception::Dataset& d) : dataset_(d) {
    ros::NodeHandle nh;
    left_ = nh.advertise<sensor_msgs::Image>("/stereo/left/image_raw", 1);
    right_ = nh.advertise<sensor_msgs::Image>("/stereo/right/image_raw", 1);
    left_info_ = nh.advertise<sensor_msgs::CameraInfo>("/stereo/left/camera_info", 1);
    right_info_ = nh.advertise<sensor_msgs::CameraInfo>("/stereo/right/camera_info", 1);
    for (const auto& f : d.frames)
      images_.push_back({cv::imread(f.left_path, cv::IMREAD_COLOR), cv::imread(f.right_path, cv::IMREAD_COLOR)});
    thread_ = std::thread([this] { run(); });
  }
  ~TestCamera() {
    running_ = false;
    thread_.join();
  }

 private:
  void run() {
    tf2_ros::TransformBroadcaster tf;
    for (std::size_t k = 0; running_.load(); ++k) {
      const auto& frame = dataset_.frames[k % dataset_.frames.size()];
      std_msgs::Header h;
      h.stamp = ros::Time::now();
      h.frame_id = "left_camera_optical_frame";
      geometry_msgs::TransformStamped t;
      t.header.stamp = h.stamp;
      t.header.frame_id = "base_link";
      t.child_frame_id = h.frame_id;
      t.transform = vfix::ros_bridge::to_transform(*frame.T_base_camera);
      tf.sendTransform(t);
      const auto& [l, r] = images_[k % images_.size()];
      sensor_msgs::CameraInfo left_info = vfix::ros_bridge::to_camera_info_msg(dataset_.calibration.left);
      sensor_msgs::CameraInfo right_info = vfix::ros_bridge::to_camera_info_msg(dataset_.calibration.right);
      left_info.header = right_info.header = h;
      left_info_.publish(left_info);
      right_info_.publish(right_info);
      left_.publish(cv_bridge::CvImage(h, "bgr8", l).toImageMsg());
      right_.publish(cv_bridge::CvImage(h, "bgr8", r).toImageMsg());
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  vfix::perception::Dataset dataset_;
  std::vector<std::pair<cv::Mat, cv::Mat>> images_;
  ros::Publisher left_, right_, left_info_, right_info_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

/// The dry run's simulated arm, master, wrist and gripper, with the parts from /vfix/parts.
void write_live_config(const fs::path& path, double duration_s) {
  std::ofstream yaml(path);
  yaml << "task: " << VFIX_DATA_DIR << "/tasks/pick_and_place.yaml\n"
       << "duration_s: " << duration_s << "\n"
       << "perception: {source: ros, topic: /vfix/parts}\n"
       << "frames:\n  T_tool_camera: {translation_m: [0.06, 0.0, -0.20], rpy_deg: [0, 0, 90]}\n"
       << "limits: {position_scale: 4.5, workspace_lo_base_m: [0.25, -0.35, 0.02], workspace_hi_base_m: [0.75, "
          "0.35, 0.45], max_master_force_N: 12, slave_timeout_ms: 10}\n"
       << "devices:\n  arm: {driver: sim-krc, cycle_ms: 5}\n  master: {driver: force-dimension, library: "
       << VFIX_FAKE_DHD << "}\n  wrist: {driver: sim-netft}\n  gripper: {driver: sim-robotiq}\n";
}

/// log.csv's time and guidance weight columns.
std::vector<std::pair<double, double>> guidance_weights(const fs::path& log) {
  std::ifstream in(log);
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string n; std::getline(header, n, ',');) names.push_back(n);
  const auto column = [&](const std::string& n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::size_t t_col = column("t"), w_col = column("guidance_weight");
  EXPECT_LT(w_col, names.size()) << line;
  std::vector<std::pair<double, double>> rows;
  while (std::getline(in, line)) {
    std::stringstream s(line);
    std::vector<std::string> fields;
    for (std::string f; std::getline(s, f, ',');) fields.push_back(f);
    if (fields.size() == names.size()) rows.emplace_back(std::stod(fields[t_col]), std::stod(fields[w_col]));
  }
  return rows;
}

/// The guidance weight's course: when it was first full, when it fell to zero, when it rose
/// again, when it was full again; and its steepest change [1/s].
struct WeightCourse {
  double first_full = -1, gone_from = -1, gone_until = -1, back_full = -1, steepest = 0;
};
WeightCourse weight_course(const std::vector<std::pair<double, double>>& rows) {
  WeightCourse c;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto [t, w] = rows[i];
    if (c.first_full < 0 && w >= 1.0) c.first_full = t;
    if (c.first_full >= 0 && c.gone_from < 0 && w == 0.0) c.gone_from = t;
    if (c.gone_from >= 0 && c.gone_until < 0 && w > 0.0) c.gone_until = t;
    if (c.gone_until >= 0 && c.back_full < 0 && w >= 1.0) c.back_full = t;
    const double dt = std::max(rows[i].first - rows[i - 1].first, 1e-3);
    c.steepest = std::max(c.steepest, std::abs(w - rows[i - 1].second) / dt);
  }
  return c;
}

// The control side of a live session (the dry run's simulated arm, master, wrist and gripper)
// takes its parts from a perception node in another process; the node is stopped and started
// again while the session runs.
TEST(LiveSessionOverRos, TheGuidanceFollowsThePartSetsFadesWhenTheNodeStopsAndRampsBack) {
  const vfix::test::TestMaster& ros_master = master();
  ASSERT_TRUE(ros::master::check()) << "roscore did not answer at " << ros_master.uri() << ":\n" << ros_master.log();
  const fs::path dir = fs::temp_directory_path() / "vfix_ros_live";
  fs::remove_all(dir);
  // Half the cameras' size: the node keeps up beside the 1 kHz loop and four peers on two cores.
  const auto render =
      run_vfix("render-dataset --out " + (dir / "sequence").string() + " --frames 3 --seed 4 --size 646x482");
  ASSERT_EQ(render.status, 0) << render.out;
  const vfix::perception::Dataset dataset = vfix::perception::load_dataset((dir / "sequence").string());
  write_live_config(dir / "live.yaml", 16);
  TestCamera camera(dataset);
  // What the control side publishes for RViz: its state at 50 Hz and the tool's pose on tf.
  std::mutex mutex;
  std::vector<vfix_msgs::SessionState> states;
  ros::NodeHandle nh;
  const ros::Subscriber states_sub = nh.subscribe<vfix_msgs::SessionState>(
      "/vfix/session", 100, boost::function<void(const vfix_msgs::SessionState::ConstPtr&)>([&](const auto& msg) {
        std::lock_guard<std::mutex> lock(mutex);
        states.push_back(*msg);
      }));
  tf2_ros::Buffer tf;
  tf2_ros::TransformListener tf_listener(tf);
  ros::AsyncSpinner spinner(1);
  spinner.start();
  auto node = std::make_unique<Process>(std::vector<std::string>{VFIX_BINARY, "perception-node"},
                                        (dir / "node_a.log").string());
  Process session({VFIX_BINARY, "teleop", "--config", (dir / "live.yaml").string(), "--out", (dir / "out").string()},
                  (dir / "session.log").string());
  std::this_thread::sleep_for(std::chrono::seconds(7));
  EXPECT_EQ(node->stop(), 0) << node->output();
  const std::string node_a = node->output();
  std::this_thread::sleep_for(std::chrono::seconds(3));
  node = std::make_unique<Process>(std::vector<std::string>{VFIX_BINARY, "perception-node"},
                                   (dir / "node_b.log").string());
  ASSERT_EQ(session.wait(60.0), 0) << session.output();
  EXPECT_EQ(node->stop(), 0) << node->output();

  std::string tf_error;
  EXPECT_TRUE(tf.canTransform("base_link", "vfix_tool", ros::Time(0), &tf_error)) << tf_error;
  spinner.stop();
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_GT(states.size(), 500u) << "50 Hz over a 16 s session";
    bool full = false;
    for (const auto& st : states) {
      EXPECT_EQ(st.phase, "free");
      EXPECT_GE(st.guidance_weight, 0.0);
      EXPECT_LE(st.guidance_weight, 1.0);
      full |= st.guidance_weight == 1.0;
      EXPECT_GT(st.master_tank_J, 0.0);
      EXPECT_TRUE(std::isfinite(st.guidance_force.x) && std::isfinite(st.tool_position.z));
    }
    EXPECT_TRUE(full);
  }
  const auto rows = guidance_weights(dir / "out" / "log.csv");
  ASSERT_GT(rows.size(), 10000u);
  // Full guidance, then none for at least a second (the node stopped), then full again.
  const WeightCourse c = weight_course(rows);
  EXPECT_GE(c.first_full, 0.0) << "the parts arrived and the guidance came in";
  ASSERT_GT(c.gone_from, 0.0) << "the guidance faded when the node stopped";
  EXPECT_GT(c.gone_until - c.gone_from, 1.0) << "and stayed off while no node ran";
  EXPECT_GT(c.back_full, c.gone_until) << "and came back with the second node";
  // Nothing jumps: down over the 0.4 s fade, up over the 0.4 s ramp.
  EXPECT_LT(c.steepest, 1.0 / 0.4 + 0.1) << "weight per second";

  std::ifstream summary_file(dir / "out" / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_file);
  const auto& r = summary.at("perception_ros");
  EXPECT_GT(r.at("received").get<int>(), 20) << summary.dump(2);
  EXPECT_EQ(r.at("refused").get<int>(), 0);
  EXPECT_GE(summary.at("faults").at("camera_gaps").get<int>(), 1);
  EXPECT_EQ(summary.at("log").at("rows_dropped").get<int>(), 0) << "publishing costs no log row";
  // Capture (the camera's stamp) to the control side's receipt, on loopback: the node's frame time
  // and two hops of serialisation.
  EXPECT_GT(r.at("age_p50_ms").get<double>(), 1.0);
  EXPECT_LT(r.at("age_p50_ms").get<double>(), 1000.0);
  std::printf(
      "FIGURES PartSet age over loopback: p50 %.1f ms, p99 %.1f ms, max %.1f ms; %d PartSets; loop body p99 %s\n",
      r.at("age_p50_ms").get<double>(), r.at("age_p99_ms").get<double>(), r.at("age_max_ms").get<double>(),
      r.at("received").get<int>(), summary.contains("loop") ? summary.at("loop").dump().c_str() : "?");
  std::printf("node A: %s\n", node_a.substr(node_a.rfind("perception-node:")).c_str());
}

// Camera side and control side on two machines: two network namespaces joined by a link with
// 20 ms delay and 5 % loss each way (netns_link.hpp). The master and the control side (the
// session with its simulated arm, master, wrist and gripper) in one, the camera and the
// perception node in the other; only PartSets and the master's XML-RPC cross the link. The link
// is cut for 3 s and restored while the session runs.
TEST(TwoMachines, PartsCrossADelayedLossyLinkAndTheGuidanceRidesOutACut) {
  const std::string why = vfix::test::DelayedLink::unavailable();
  if (!why.empty()) GTEST_SKIP() << "two network namespaces cannot be made here: " << why;
  const fs::path dir = fs::temp_directory_path() / "vfix_ros_two_machines";
  fs::remove_all(dir);
  const auto render =
      run_vfix("render-dataset --out " + (dir / "sequence").string() + " --frames 3 --seed 4 --size 646x482");
  ASSERT_EQ(render.status, 0) << render.out;
  write_live_config(dir / "live.yaml", 20);
  vfix::test::DelayedLink link(0.020, 0.05, 7);
  const std::string uri = "ROS_MASTER_URI=http://" + link.address_a() + ":11311";
  const std::string home = "ROS_HOME=" + (dir / "ros").string();
  auto in = [&](const std::string& ns, const std::string& ip, std::vector<std::string> command) {
    std::vector<std::string> argv{"ip", "netns", "exec", ns, "env", uri, "ROS_IP=" + ip, home};
    argv.insert(argv.end(), command.begin(), command.end());
    return argv;
  };
  const std::string a = link.ns_a(), b = link.ns_b(), ip_a = link.address_a(), ip_b = link.address_b();
  Process roscore(in(a, ip_a, {"roscore", "-p", "11311"}), (dir / "roscore.log").string());
  bool up = false;
  for (int i = 0; i < 30 && !up; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    Process probe(in(b, ip_b, {"rosnode", "list"}), (dir / "probe.log").string());
    up = probe.wait(10.0) == 0;
  }
  ASSERT_TRUE(up) << "no master across the link:\n" << roscore.output();
  Process camera(in(b, ip_b, {fs::read_symlink("/proc/self/exe").string(), "--camera", (dir / "sequence").string()}),
                 (dir / "camera.log").string());
  Process node(in(b, ip_b, {VFIX_BINARY, "perception-node"}), (dir / "node.log").string());
  Process session(
      in(a, ip_a, {VFIX_BINARY, "teleop", "--config", (dir / "live.yaml").string(), "--out", (dir / "out").string()}),
      (dir / "session.log").string());
  std::this_thread::sleep_for(std::chrono::seconds(9));
  link.cut(true);
  std::this_thread::sleep_for(std::chrono::seconds(3));
  link.cut(false);
  ASSERT_EQ(session.wait(90.0), 0) << session.output();
  EXPECT_EQ(node.stop(), 0) << node.output();
  camera.stop();

  const WeightCourse c = weight_course(guidance_weights(dir / "out" / "log.csv"));
  EXPECT_GE(c.first_full, 0.0) << "PartSets crossed the link";
  ASSERT_GT(c.gone_from, 0.0) << "the guidance faded while the link was cut\n" << session.output();
  EXPECT_GT(c.back_full, c.gone_until) << "and came back when it was restored";
  EXPECT_LT(c.steepest, 1.0 / 0.4 + 0.1) << "weight per second";
  std::ifstream summary_file(dir / "out" / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_file);
  const auto& r = summary.at("perception_ros");
  EXPECT_GT(r.at("received").get<int>(), 20) << summary.dump(2);
  // At least the link's one-way delay between capture and use; none used older than the limit
  // (those held up behind the cut arrive in a burst when it is restored, and are left out).
  EXPECT_GT(r.at("age_p50_ms").get<double>(), 20.0);
  EXPECT_LE(r.at("age_max_ms").get<double>(), 500.0);
  std::printf(
      "FIGURES PartSet age through 20 ms / 5 %% loss: p50 %.1f ms, p99 %.1f ms, max %.1f ms; %d PartSets used, %d "
      "stale; link carried %llu packets, dropped %llu; loop %s\n",
      r.at("age_p50_ms").get<double>(), r.at("age_p99_ms").get<double>(), r.at("age_max_ms").get<double>(),
      r.at("received").get<int>(), r.at("stale").get<int>(), static_cast<unsigned long long>(link.carried()),
      static_cast<unsigned long long>(link.dropped()), summary.at("loop").dump().c_str());
  const std::string n = node.output();
  std::printf("node: %s\n", n.substr(n.rfind("perception-node:")).c_str());
}

struct FixtureRow {
  double stamp = 0, x = 0, y = 0, z = 0;
  std::string track_id, class_name, role_free, role_holding;
};

std::vector<FixtureRow> read_fixtures(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<FixtureRow> rows;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::vector<std::string> f;
    for (std::string x; std::getline(s, x, ',');) f.push_back(x);
    if (f.size() != 9) continue;
    rows.push_back({std::stod(f[0]), std::stod(f[4]), std::stod(f[5]), std::stod(f[6]), f[2], f[3], f[7], f[8]});
  }
  return rows;
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

/// What the simulated session says on ROS, as a user's node receives it.
struct SimTopics {
  std::mutex mutex;
  std::vector<double> clock;
  std::vector<ros::Time> images;
  std::vector<vfix_msgs::PartSet> part_sets;
  std::vector<visualization_msgs::MarkerArray> fields;
  std::vector<vfix_msgs::SessionState> states;
  std::vector<geometry_msgs::TransformStamped> tool_poses;
  std::vector<std::pair<ros::Time, std::uint32_t>> clouds;  // stamp, points
  std::vector<ros::Subscriber> subscribers;

  SimTopics() {
    ros::NodeHandle nh;
    subscribers.push_back(nh.subscribe<rosgraph_msgs::Clock>(
        "/clock", 1000, boost::function<void(const rosgraph_msgs::Clock::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          clock.push_back(m->clock.toSec());
        })));
    subscribers.push_back(nh.subscribe<sensor_msgs::Image>(
        "/stereo/left/image_raw", 100,
        boost::function<void(const sensor_msgs::Image::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          images.push_back(m->header.stamp);
        })));
    subscribers.push_back(nh.subscribe<vfix_msgs::PartSet>(
        "/vfix/parts", 100, boost::function<void(const vfix_msgs::PartSet::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          part_sets.push_back(*m);
        })));
    subscribers.push_back(nh.subscribe<visualization_msgs::MarkerArray>(
        "/vfix/fields", 100,
        boost::function<void(const visualization_msgs::MarkerArray::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          fields.push_back(*m);
        })));
    subscribers.push_back(nh.subscribe<vfix_msgs::SessionState>(
        "/vfix/session", 1000, boost::function<void(const vfix_msgs::SessionState::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          states.push_back(*m);
        })));
    subscribers.push_back(nh.subscribe<sensor_msgs::PointCloud2>(
        "/vfix/cloud", 100, boost::function<void(const sensor_msgs::PointCloud2::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          clouds.emplace_back(m->header.stamp, m->width * m->height);
        })));
    subscribers.push_back(nh.subscribe<tf2_msgs::TFMessage>(
        "/tf", 1000, boost::function<void(const tf2_msgs::TFMessage::ConstPtr&)>([this](const auto& m) {
          std::lock_guard<std::mutex> lock(mutex);
          for (const auto& t : m->transforms) tool_poses.push_back(t);
        })));
  }
};

// `vfix teleop --sim --ros`, lock-stepped: the session publishes on its own clock what a camera
// driver and vfix's nodes would, and the camera side run as a separate process (vfix
// perception-node, on the images the session publishes) gives the session the same fixtures,
// frame by frame, as its own detector does.
TEST(SimSessionOverRos, TheCameraSideInAnotherProcessGivesTheSessionItsOwnDetectorsFixturesFrameByFrame) {
  const vfix::test::TestMaster& ros_master = master();
  ASSERT_TRUE(ros::master::check()) << "roscore did not answer at " << ros_master.uri() << ":\n" << ros_master.log();
  const fs::path dir = fs::temp_directory_path() / ("vfix_ros_sim_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string trial = " --sim --ros --lockstep --seed 2 --max-duration 2 --no-plots";
  ros::AsyncSpinner spinner(1);
  spinner.start();

  // 1. The session with its own detector, and what it publishes.
  auto topics = std::make_unique<SimTopics>();
  const auto own = run_vfix("teleop" + trial + " --out " + (dir / "own").string());
  ASSERT_EQ(own.status, 0) << own.out;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the last messages in flight
  bool sim_time_left = true;
  EXPECT_FALSE(ros::param::get("/use_sim_time", sim_time_left)) << "/use_sim_time is put back as it was (unset)";
  const nlohmann::json own_summary = read_json(dir / "own" / "summary.json");
  const auto& ros_figures = own_summary.at("ros");
  const auto frames = ros_figures.at("frames_published").get<std::size_t>();
  EXPECT_EQ(frames, 61u) << "30 Hz over 2 s of session time, the first at t = 0";
  {
    std::lock_guard<std::mutex> lock(topics->mutex);
    // /clock: the session's time, advancing only; 2 s of it (the run took longer on the wall).
    ASSERT_GT(topics->clock.size(), 20u);
    EXPECT_TRUE(std::is_sorted(topics->clock.begin(), topics->clock.end()));
    EXPECT_NEAR(topics->clock.back() - topics->clock.front(), 2.0, 0.1);
    // Every image on the camera's 30 Hz grid of session time (to the loop's 1 ms), within the
    // clock's span.
    ASSERT_GE(topics->images.size(), frames - 2) << "images lost on the way";
    const double first = topics->images.front().toSec();
    for (const ros::Time& t : topics->images) {
      const double since = t.toSec() - first;
      EXPECT_NEAR(since, std::round(since * 30.0) / 30.0, 0.0011) << "an image off the camera's period";
      EXPECT_LE(t.toSec(), topics->clock.back() + 1e-6);
    }
    // The parts of each frame, stamped exactly as its images, and the tool's pose on tf at that stamp.
    ASSERT_GE(topics->part_sets.size(), frames - 2);
    std::size_t with_pose = 0;
    for (const auto& set : topics->part_sets) {
      EXPECT_NE(std::find(topics->images.begin(), topics->images.end(), set.header.stamp), topics->images.end());
      EXPECT_EQ(set.header.frame_id, "base_link");
      for (const auto& pose : topics->tool_poses)
        with_pose += pose.header.stamp == set.header.stamp && pose.child_frame_id == "tool0";
    }
    EXPECT_GE(with_pose, topics->part_sets.size() - 2);
    // The height-cut cloud of each frame: the parts above the table, at the images' stamps.
    ASSERT_GE(topics->clouds.size(), frames - 3);
    for (const auto& [stamp, points] : topics->clouds) {
      EXPECT_NE(std::find(topics->images.begin(), topics->images.end(), stamp), topics->images.end());
      EXPECT_GT(points, 1000u) << "three bolts, the block and a distractor above the table";
    }
    // The fields of the last PartSet: a reach sphere for each bolt (they attract with the gripper
    // open), each bolt and the fixture once a part is held, and the force slice.
    const vfix_msgs::PartSet& last = topics->part_sets.back();
    const auto bolts = std::count_if(last.parts.begin(), last.parts.end(),
                                     [](const vfix_msgs::Part& p) { return p.class_name == "bolt"; });
    ASSERT_GT(bolts, 0);
    const auto fixture_seen = std::count_if(last.parts.begin(), last.parts.end(),
                                            [](const vfix_msgs::Part& p) { return p.class_name == "fixture"; });
    const visualization_msgs::MarkerArray* fields = nullptr;
    for (const auto& f : topics->fields)
      if (!f.markers.empty() && f.markers.front().header.stamp == last.header.stamp) fields = &f;
    ASSERT_NE(fields, nullptr) << "no /vfix/fields for the last PartSet";
    long free_reach = 0, holding_reach = 0;
    std::size_t force_lines = 0;
    for (const auto& m : fields->markers) {
      if (m.action != visualization_msgs::Marker::ADD) continue;
      free_reach += m.ns == "free/reach";
      holding_reach += m.ns == "holding/reach";
      if (m.ns == "free/force") {
        EXPECT_EQ(m.type, visualization_msgs::Marker::LINE_LIST);
        force_lines = m.points.size() / 2;
        // Each line from a grid point towards the pull: near a bolt (inside its reach), towards it.
        for (std::size_t i = 0; i + 1 < m.points.size(); i += 2) {
          const auto& a = m.points[i];
          const auto& b = m.points[i + 1];
          for (const vfix_msgs::Part& p : last.parts) {
            if (p.class_name != "bolt") continue;
            const double dx = p.position.x - a.x, dy = p.position.y - a.y, dz = p.position.z - a.z;
            if (std::sqrt(dx * dx + dy * dy + dz * dz) > 0.025) continue;  // nearer this bolt than any other
            EXPECT_GT((b.x - a.x) * dx + (b.y - a.y) * dy + (b.z - a.z) * dz, 0.0) << "a pull away from a bolt";
          }
        }
      }
    }
    EXPECT_EQ(free_reach, bolts);
    EXPECT_EQ(holding_reach, bolts + fixture_seen);
    EXPECT_GT(force_lines, 50u);
    // The session's state, stamped on the session's clock.
    ASSERT_GT(topics->states.size(), 20u);
    for (const auto& st : topics->states) {
      EXPECT_GE(st.header.stamp.toSec(), topics->clock.front() - 0.05);
      EXPECT_LE(st.header.stamp.toSec(), topics->clock.back() + 1e-6);
    }
    EXPECT_EQ(topics->states.back().phase, "free");
    EXPECT_GT(topics->states.back().guidance_weight, 0.5);
  }
  topics.reset();

  // 2. The same trial with the parts from vfix perception-node in another process.
  Process session({VFIX_BINARY, "teleop", "--sim", "--ros", "--lockstep", "--seed", "2", "--max-duration", "2",
                   "--no-plots", "--perception", "ros", "--out", (dir / "node").string()},
                  (dir / "session.log").string());
  Process node({VFIX_BINARY, "perception-node", "--duration", "120"}, (dir / "node.log").string());
  ASSERT_EQ(session.wait(180.0), 0) << session.output() << node.output();
  node.stop();
  const nlohmann::json node_summary = read_json(dir / "node" / "summary.json");
  EXPECT_EQ(node_summary.at("perception").at("source"), "ros");
  const auto& r = node_summary.at("ros");
  EXPECT_EQ(r.at("frames_published").get<std::size_t>(), frames);
  // Each frame's PartSet waited for (the last frame's comes after the session's end), none refused,
  // and each used 30 ms of session time after its capture, as the session's own detector's.
  EXPECT_GE(r.at("part_sets_received").get<std::size_t>(), frames - 1);
  EXPECT_EQ(r.at("part_sets_refused").get<int>(), 0);
  EXPECT_NEAR(r.at("part_set_age_p50_s").get<double>(), 0.03, 0.002);
  EXPECT_LT(r.at("part_set_age_max_s").get<double>(), 0.1) << "a frame sent again is answered late";
  const std::vector<FixtureRow> mine = read_fixtures(dir / "own" / "fixtures.csv"),
                                theirs = read_fixtures(dir / "node" / "fixtures.csv");
  ASSERT_GT(theirs.size(), 100u);
  ASSERT_GE(mine.size(), theirs.size());
  for (std::size_t i = 0; i < theirs.size(); ++i) {
    const FixtureRow &a = mine[i], &b = theirs[i];
    EXPECT_NEAR(a.stamp, b.stamp, 1e-6) << "row " << i;
    EXPECT_EQ(a.track_id + a.class_name + a.role_free + a.role_holding,
              b.track_id + b.class_name + b.role_free + b.role_holding)
        << "row " << i;
    EXPECT_LT(std::hypot(a.x - b.x, a.y - b.y, a.z - b.z), 1e-6) << "row " << i;
  }
  // ...so the operator's trial is the same trial.
  EXPECT_NEAR(node_summary.at("path_length_m").get<double>(), own_summary.at("path_length_m").get<double>(), 1e-6);
  std::printf("FIGURES sim on ROS: %zu frames (%s sent again); own detector: %s ms median; perception-node: %s\n",
              frames, r.at("frames_resent").dump().c_str(),
              own_summary.at("perception").at("detect_ms_median").dump().c_str(),
              node.output().substr(node.output().rfind("perception-node:")).c_str());

  // 3. Parts from a topic nobody publishes: the session says what is missing, and does not start.
  const auto alone = run_vfix("teleop" + trial + " --perception ros --ros-wait 2 --out " + (dir / "alone").string());
  EXPECT_NE(alone.status, 0);
  EXPECT_NE(alone.out.find("/vfix/parts"), std::string::npos) << alone.out;
  EXPECT_NE(alone.out.find("perception-node"), std::string::npos) << alone.out;
  spinner.stop();
}

}  // namespace

// `--camera DATASET`: this program as the camera side's stereo camera (the two-machine test starts
// it inside a namespace); otherwise the tests.
int main(int argc, char** argv) {
  if (argc == 3 && std::string(argv[1]) == "--camera") {
    ros::init(argc, argv, "vfix_test_camera");
    TestCamera camera(vfix::perception::load_dataset(argv[2]));
    while (ros::ok()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return 0;
  }
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
