// The camera side as a ROS node, as a user runs it: roscore, `rosbag play` of a rendered bag,
// `vfix perception-node`, and what arrives on /vfix/parts and /vfix/markers (read here with
// roscpp and with `rostopic echo`).
#include <gtest/gtest.h>
#include <ros/ros.h>
#include <vfix_msgs/PartSet.h>
#include <visualization_msgs/MarkerArray.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "cli_runner.hpp"
#include "ros_processes.hpp"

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

  vfix::test::TestMaster master(dir / "ros");
  ros::init(std::map<std::string, std::string>{}, "vfix_test_listener", ros::init_options::NoSigintHandler);
  for (int i = 0; i < 150 && !ros::master::check(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(ros::master::check()) << "roscore did not answer at " << master.uri() << ":\n" << master.log();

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
}

}  // namespace
