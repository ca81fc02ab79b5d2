// vfix detect: the perception pipeline over every frame of a recorded dataset.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>

#include <octomap/OcTree.h>

#include "commands.hpp"
#include "vfix/constraints/occupancy.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/perception/evaluation.hpp"
#include "vfix/perception/part_detector.hpp"
#include "vfix/perception/part_tracker.hpp"
#if VFIX_HAVE_ROS
#include "vfix/ros/stereo_bag.hpp"
#endif

namespace vfix::tools {
namespace {

cv::Mat colour_disparity(const cv::Mat& disparity) {
  double lo = 0, hi = 1;
  cv::Mat valid = disparity == disparity;  // not NaN
  cv::minMaxLoc(disparity, &lo, &hi, nullptr, nullptr, valid);
  cv::Mat scaled, colour;
  disparity.convertTo(scaled, CV_8U, 255.0 / std::max(1e-6, hi - lo), -lo * 255.0 / std::max(1e-6, hi - lo));
  cv::applyColorMap(scaled, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), ~valid);
  return colour;
}

cv::Mat overlay(const perception::FrameResult& r, const std::vector<int>& ids, const perception::StereoCalibration& c,
                const std::optional<Eigen::Isometry3d>& pose) {
  cv::Mat out = r.left_rect.channels() == 3 ? r.left_rect.clone() : cv::Mat();
  if (out.empty()) cv::cvtColor(r.left_rect, out, cv::COLOR_GRAY2BGR);
  if (!r.height_cut_mask.empty()) {
    cv::Mat tint(out.size(), CV_8UC3, cv::Scalar(0, 200, 255));
    cv::Mat dilated;
    cv::resize(r.height_cut_mask, dilated, out.size(), 0, 0, cv::INTER_NEAREST);
    cv::dilate(dilated, dilated, cv::Mat());
    cv::Mat blended;
    cv::addWeighted(out, 0.6, tint, 0.4, 0, blended);
    blended.copyTo(out, dilated);
  }
  const Eigen::Isometry3d T_camera_base = pose.value_or(Eigen::Isometry3d::Identity()).inverse();
  for (std::size_t i = 0; i < r.detections.size(); ++i) {
    const auto& d = r.detections[i];
    const cv::Scalar colour = d.class_name == "fixture" ? cv::Scalar(255, 255, 0) : cv::Scalar(0, 255, 0);
    if (d.image_oriented_box.size.area() > 0) {
      cv::Point2f corners[4];
      d.image_oriented_box.points(corners);
      for (int k = 0; k < 4; ++k) cv::line(out, corners[k], corners[(k + 1) % 4], colour, 2);
    } else {
      cv::rectangle(out, d.image_box, colour, 2);
    }
    const Eigen::Vector3d p = T_camera_base * d.p_base;
    const cv::Point px(static_cast<int>(c.focal_px() * p.x() / p.z() + c.left.P(0, 2)),
                       static_cast<int>(c.focal_px() * p.y() / p.z() + c.left.P(1, 2)));
    cv::drawMarker(out, px, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 14, 2);
    cv::putText(out, d.class_name + " " + std::to_string(ids[i]), d.image_box.tl() + cv::Point(0, -6),
                cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2);
  }
  return out;
}

/// One stereo pair to detect in, from a dataset folder or a bag.
struct InputFrame {
  double stamp_s = 0;
  std::string stamp_text;  ///< As the output rows carry it.
  std::string name;        ///< For messages: the left image's file, or the bag and stamp.
  cv::Mat left, right;
  std::optional<Eigen::Isometry3d> T_base_camera;
};

/// A recording's frames in order, whatever holds them.
struct Recording {
  perception::StereoCalibration calibration;
  bool has_camera_poses = false;
  std::size_t frame_count = 0;  ///< For progress output (an upper bound for a bag).
  std::vector<perception::GroundTruthPart> ground_truth;
  std::function<bool(InputFrame*)> next;
  std::function<std::string()> unpaired_note = [] { return std::string(); };
};

struct BagOptions {
  std::string left_image, right_image, left_info, right_info, base_frame;
  double max_tf_gap_s = 0.2;
  bool rectified = false;
};

Recording open_folder(const std::string& dir) {
  auto ds = std::make_shared<perception::Dataset>(perception::load_dataset(dir));
  Recording r;
  r.calibration = ds->calibration;
  r.has_camera_poses = ds->has_camera_poses;
  r.frame_count = ds->frames.size();
  r.ground_truth = ds->ground_truth;
  r.next = [ds, k = std::size_t{0}](InputFrame* f) mutable {
    if (k == ds->frames.size()) return false;
    const auto& frame = ds->frames[k++];
    std::ostringstream stamp;
    stamp.precision(9);
    stamp << frame.stamp_s;
    f->stamp_s = frame.stamp_s;
    f->stamp_text = stamp.str();
    f->name = frame.left_path;
    f->left = perception::read_image(frame.left_path, cv::IMREAD_UNCHANGED);
    f->right = perception::read_image(frame.right_path, cv::IMREAD_UNCHANGED);
    f->T_base_camera = frame.T_base_camera;
    return true;
  };
  return r;
}

#if VFIX_HAVE_ROS
Recording open_bag(const std::string& path, const BagOptions& o) {
  ros_bridge::StereoBagOptions options;
  options.topics.left_image = o.left_image;
  options.topics.right_image = o.right_image;
  options.topics.left_info = o.left_info;
  options.topics.right_info = o.right_info;
  options.topics.base_frame = o.base_frame;
  options.max_tf_gap_s = o.max_tf_gap_s;
  options.rectified = o.rectified;
  auto reader = std::make_shared<ros_bridge::StereoBagReader>(path, options);
  Recording r;
  r.calibration = reader->calibration();
  r.has_camera_poses = reader->has_camera_poses();
  r.frame_count = reader->left_image_count();
  r.next = [reader, path](InputFrame* f) {
    ros_bridge::BagStereoFrame frame;
    if (!reader->next(&frame)) return false;
    f->stamp_s = frame.stamp_s;
    f->stamp_text = frame.stamp_text;
    f->name = path + " at " + frame.stamp_text;
    f->left = frame.left;
    f->right = frame.right;
    f->T_base_camera = frame.T_base_camera;
    return true;
  };
  r.unpaired_note = [reader] {
    const std::size_t n = reader->unpaired_images();
    return n == 0 ? std::string()
                  : std::to_string(n) + " images had no partner with the same header stamp and were skipped";
  };
  return r;
}
#endif

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::function<int()> add_detect_command(CLI::App& app) {
  struct Options {
    std::string dataset, task, out;
    BagOptions bag{"/stereo/left/image_raw", "/stereo/right/image_raw", "/stereo/left/camera_info",
                   "/stereo/right/camera_info", "base_link"};
    int save_cloud = -1, octree = -1;
    double octree_resolution = 0.005;
    bool evaluate = false, no_images = false, explain = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "detect", "Detect the task's parts in every frame of a recorded stereo dataset (a folder or a ROS bag)");
  cmd->footer(
      "Writes DIR/parts.csv (stamp,track_id,class,x,y,z; base frame, metres; one row per part detected in each "
      "frame),\n"
      "DIR/timing.csv (per-stage milliseconds), DIR/overlay/NNNNNN.png and DIR/disparity/NNNNNN.png; prints a "
      "summary.\n"
      "DIR/poses.csv: the 6-DoF pose of every part that has one (stamp,track_id,class,tx,ty,tz,qx,qy,qz,qw,rmse_mm,\n"
      "inlier_ratio): the fixture's from its footprint, a bolt's when the task gives a CAD model (perception: "
      "cad_models:);\n"
      "rmse_mm and inlier_ratio (of the registration) are empty for a pose that no registration made.\n"
      "With --evaluate, DIR/evaluation.csv: class,outcome,truth_id,error_mm, one row per sighting (found, missed,\n"
      "false).\n"
      "The dataset layout is documented in data/README.md; the task file's perception: section in docs/perception.md.\n"
      "A ROS 1 bag (FILE.bag): sensor_msgs/Image + CameraInfo of each camera, paired by header stamp, the left\n"
      "camera's pose from /tf and /tf_static; each row's stamp is the images' header stamp (docs/ros.md).");
  cmd->add_option("DATASET", o->dataset, "Dataset folder, or a ROS 1 bag")->required()->check(CLI::ExistingPath);
  cmd->add_option("--task", o->task, "Task YAML file (its perception: section); default: DIR/task.yaml if present")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", o->out, "Output folder")->required();
  cmd->add_option("--save-cloud", o->save_cloud, "Also write frame N's base-frame cloud as DIR/cloud_NNNNNN.ply");
  cmd->add_option(
      "--octree", o->octree,
      "Also write frame N's occupancy octree of the scene above the table as DIR/octree_NNNNNN.bt (OctoMap)");
  cmd->add_option("--octree-resolution", o->octree_resolution, "Octree voxel [m]")->capture_default_str();
  cmd->add_flag("--evaluate", o->evaluate, "Score against the dataset's ground_truth.csv (match radius 10 mm)");
  cmd->add_flag("--no-images", o->no_images, "Skip the overlay and disparity images");
  cmd->add_flag(
      "--explain", o->explain,
      "Also write DIR/bolt_tests.csv: every standing cluster the bolt tests looked at, accepted or where and why "
      "turned down "
      "(stamp,stage,reason,x,y,z,height_m,top_width_m,shoulder_m,fill,rectangularity,profile)");
  std::vector<CLI::Option*> bag_only{
      cmd->add_option("--left-image", o->bag.left_image, "Bag: left sensor_msgs/Image topic")->capture_default_str(),
      cmd->add_option("--right-image", o->bag.right_image, "Bag: right image topic")->capture_default_str(),
      cmd->add_option("--left-info", o->bag.left_info, "Bag: left sensor_msgs/CameraInfo topic")->capture_default_str(),
      cmd->add_option("--right-info", o->bag.right_info, "Bag: right CameraInfo topic")->capture_default_str(),
      cmd->add_option("--base-frame", o->bag.base_frame, "Bag: the tf frame results are expressed in")
          ->capture_default_str(),
      cmd->add_option("--max-tf-gap", o->bag.max_tf_gap_s,
                      "Bag: longest interval [s] a camera pose may be interpolated across")
          ->capture_default_str()
          ->check(CLI::PositiveNumber),
      cmd->add_flag("--rectified", o->bag.rectified,
                    "Bag: the images are rectified already (else the CameraInfo tells: identity R, zero D)")};
  return [o, bag_only]() {
    namespace fs = std::filesystem;
    const bool is_bag = !fs::is_directory(o->dataset);
    if (!is_bag) {
      for (const CLI::Option* option : bag_only)
        if (option->count() > 0)
          throw std::runtime_error("detect: " + option->get_name() + " applies to a bag; " + o->dataset +
                                   " is a dataset folder");
    }
#if VFIX_HAVE_ROS
    Recording ds = is_bag ? open_bag(o->dataset, o->bag) : open_folder(o->dataset);
#else
    if (is_bag)
      throw std::runtime_error("detect: " + o->dataset +
                               " is not a folder, and this vfix was built without ROS, so it reads no bags "
                               "(scripts/install-deps.sh installs ROS 1; CMake option VFIX_ROS)");
    Recording ds = open_folder(o->dataset);
#endif
    // A dataset folder may carry its own task (what its user knows about the fixture).
    std::string task = o->task;
    if (task.empty() && !is_bag && fs::is_regular_file(fs::path(o->dataset) / "task.yaml")) {
      task = (fs::path(o->dataset) / "task.yaml").string();
      std::cerr << "detect: task " << task << " (the dataset's own; --task names another)\n";
    }
    const perception::DetectorConfig config =
        task.empty() ? perception::DetectorConfig{} : perception::load_detector_config(task);
    if (o->evaluate && ds.ground_truth.empty()) {
      throw std::runtime_error("detect --evaluate: " + o->dataset +
                               (is_bag ? " is a bag: it carries no ground truth" : " has no ground_truth.csv"));
    }
    if (!ds.has_camera_poses) {
      std::cerr << "detect: " << o->dataset << (is_bag ? " has no /tf" : " has no camera_poses.txt")
                << ": results are in the left camera's frame\n";
    }
    const fs::path out(o->out);
    fs::create_directories(out);
    if (!o->no_images) {
      fs::create_directories(out / "overlay");
      fs::create_directories(out / "disparity");
    }
    perception::PartDetector detector(ds.calibration, config);
    perception::PartTracker tracker;
    // Written whole at the end (temporary name, then renamed): a failed run leaves no partial file.
    std::ostringstream parts, timing;
    parts << "stamp,track_id,class,x,y,z\n";
    timing << "stamp,rectify_ms,disparity_ms,cloud_ms,plane_ms,colour_ms,cut_ms,clusters_ms,refine_ms,cad_ms,tracking_"
              "ms,total_ms\n";
    std::ostringstream poses, bolt_tests;
    poses << "stamp,track_id,class,tx,ty,tz,qx,qy,qz,qw,rmse_mm,inlier_ratio\n";
    bolt_tests << "stamp,stage,reason,x,y,z,height_m,top_width_m,shoulder_m,fill,rectangularity,profile\n";
    bolt_tests.precision(6);
    poses.precision(9);
    parts.precision(9);
    std::vector<perception::ReportedPart> reported;
    std::map<std::string, std::vector<double>> stage_ms;
    std::map<std::string, int> found;
    const auto start = std::chrono::steady_clock::now();
    InputFrame frame;
    std::size_t k = 0;
    for (; ds.next(&frame); ++k) {
      const cv::Mat& left = frame.left;
      const cv::Mat& right = frame.right;
      if (left.channels() == 1 && !config.fixture_class.empty()) {
        throw std::runtime_error(frame.name + ": a grey image: the colour-marked class '" + config.fixture_class +
                                 "' needs colour images (perception.hue_min..hue_max)");
      }
      perception::FrameResult r = detector.detect(left, right, frame.T_base_camera);
      const auto t0 = std::chrono::steady_clock::now();
      const std::vector<int> ids = tracker.update(r.detections);
      const double tracking_ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      if (!r.table_found) std::cerr << "\ndetect: frame " << k << ": no table plane found\n";
      for (std::size_t i = 0; i < r.detections.size(); ++i) {
        // The tracked (smoothed) position of the part this detection belongs to.
        Eigen::Vector3d p = r.detections[i].p_base;
        for (const auto& t : tracker.tracks())
          if (t.id == ids[i]) p = t.p_base;
        parts << frame.stamp_text << "," << ids[i] << "," << r.detections[i].class_name << "," << p.x() << "," << p.y()
              << "," << p.z() << "\n";
        reported.push_back({frame.stamp_s, ids[i], r.detections[i].class_name, p});
        if (const auto& d = r.detections[i]; d.T_base_part) {
          const Eigen::Isometry3d& T = *d.T_base_part;
          const Eigen::Quaterniond q(T.linear());
          poses << frame.stamp_text << "," << ids[i] << "," << d.class_name << "," << T.translation().x() << ","
                << T.translation().y() << "," << T.translation().z() << "," << q.x() << "," << q.y() << "," << q.z()
                << "," << q.w() << ",";
          if (d.registered)
            poses << d.cad_rmse_m * 1000 << "," << d.cad_inlier_ratio;
          else
            poses << ",";
          poses << "\n";
        }
        ++found[r.detections[i].class_name];
      }
      for (const perception::BoltTest& c : r.bolt_tests) {
        bolt_tests << frame.stamp_text << "," << c.stage << ",\"" << c.reason << "\"," << c.p_base.x() << ","
                   << c.p_base.y() << "," << c.p_base.z() << "," << c.height_m << "," << c.top_width_m << ","
                   << c.shoulder_m << "," << c.fill << "," << c.rectangularity << ",\"";
        for (std::size_t i = 0; i < c.profile.size(); ++i)
          bolt_tests << (i ? ";" : "") << c.profile[i].x() << ":" << c.profile[i].y() << ":" << c.profile[i].z();
        bolt_tests << "\"\n";
      }
      const auto& t = r.times;
      const double total = t.wall_ms + tracking_ms;
      timing << frame.stamp_text << "," << t.rectify_ms << "," << t.disparity_ms << "," << t.cloud_ms << ","
             << t.plane_ms << "," << t.colour_ms << "," << t.cut_ms << "," << t.clusters_ms << "," << t.refine_ms << ","
             << t.cad_ms << "," << tracking_ms << "," << total << "\n";
      for (const auto& [name, ms] : std::initializer_list<std::pair<const char*, double>>{{"rectify", t.rectify_ms},
                                                                                          {"disparity", t.disparity_ms},
                                                                                          {"cloud", t.cloud_ms},
                                                                                          {"plane", t.plane_ms},
                                                                                          {"colour", t.colour_ms},
                                                                                          {"cut", t.cut_ms},
                                                                                          {"clusters", t.clusters_ms},
                                                                                          {"refine", t.refine_ms},
                                                                                          {"cad", t.cad_ms},
                                                                                          {"tracking", tracking_ms},
                                                                                          {"total", total}}) {
        stage_ms[name].push_back(ms);
      }
      if (!o->no_images) {
        char name[32];
        std::snprintf(name, sizeof name, "%06zu.png", k);
        for (const auto& [file, image] :
             {std::pair<fs::path, cv::Mat>{out / "overlay" / name,
                                           overlay(r, ids, ds.calibration, frame.T_base_camera)},
              std::pair<fs::path, cv::Mat>{out / "disparity" / name, colour_disparity(r.disparity)}}) {
          if (!cv::imwrite(file.string(), image)) throw std::runtime_error(file.string() + ": cannot write");
        }
      }
      if (static_cast<int>(k) == o->octree) {
        // The height-cut cloud, seen from the camera: rays clear free space (the constraints
        // library's occupancy fixture is built from this tree).
        const auto t_oct = std::chrono::steady_clock::now();
        std::vector<Eigen::Vector3d> points;
        points.reserve(r.cut_points_base.size());
        for (const auto& p : r.cut_points_base) points.push_back(p.cast<double>());
        const Eigen::Vector3d origin = frame.T_base_camera.value_or(Eigen::Isometry3d::Identity()).translation();
        const auto tree = constraints::build_occupancy_tree(points, origin, o->octree_resolution, 2.0);
        char name[32];
        std::snprintf(name, sizeof name, "octree_%06zu.bt", k);
        if (!tree->writeBinary((out / name).string()))
          throw std::runtime_error("detect: cannot write " + (out / name).string());
        const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_oct).count();
        std::cerr << "\ndetect: frame " << k << ": octree of " << points.size() << " points, "
                  << constraints::occupied_voxel_centres(*tree).size() << " occupied voxels, " << ms << " ms\n";
      }
      if (static_cast<int>(k) == o->save_cloud) {
        char name[32];
        std::snprintf(name, sizeof name, "cloud_%06zu.ply", k);
        detector.save_last_cloud((out / name).string());
      }
      const std::size_t of = std::max(ds.frame_count, k + 1);
      const int width = 30, done = static_cast<int>((k + 1) * width / of);
      std::cerr << "\rdetect [" << std::string(done, '#') << std::string(width - done, ' ') << "] " << k + 1 << "/"
                << of << std::flush;
    }
    std::cerr << '\n';
    if (k == 0) throw std::runtime_error("detect: " + o->dataset + " holds no stereo pair");
    if (const std::string note = ds.unpaired_note(); !note.empty())
      std::cerr << "detect: " << o->dataset << ": " << note << "\n";
    core::write_file_whole((out / "parts.csv").string(), parts.str());
    core::write_file_whole((out / "poses.csv").string(), poses.str());
    core::write_file_whole((out / "timing.csv").string(), timing.str());
    if (o->explain) core::write_file_whole((out / "bolt_tests.csv").string(), bolt_tests.str());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("detect: %zu frames of %s\n", k, o->dataset.c_str());
    for (const auto& [cls, n] : found)
      std::printf("  %-8s %d detections (%.1f per frame)\n", cls.c_str(), n, double(n) / k);
    std::printf("  median ms per stage:");
    for (const char* name : {"rectify", "disparity", "cloud", "plane", "colour", "cut", "clusters", "refine", "cad",
                             "tracking", "total"}) {
      std::printf(" %s %.1f", name, median(stage_ms[name]));
    }
    std::printf("\n  %.2f frames per second (with image I/O)\n", k / seconds);
    if (o->evaluate) {
      // One row per sighting, for scores over many datasets (scripts/eval-random-scenes.sh).
      std::ostringstream sightings;
      sightings << "class,outcome,truth_id,error_mm\n";
      const auto scores = perception::evaluate_parts(reported, ds.ground_truth);
      for (const auto& [cls, s] : scores) {
        for (std::size_t i = 0; i < s.errors_m.size(); ++i)
          sightings << cls << ",found," << s.found_ids[i] << "," << 1000 * s.errors_m[i] << "\n";
        for (int id : s.missed_ids) sightings << cls << ",missed," << id << ",\n";
        for (int i = 0; i < s.false_positives; ++i) sightings << cls << ",false,,\n";
      }
      core::write_file_whole((out / "evaluation.csv").string(), sightings.str());
      for (const auto& [cls, s] : scores) {
        std::printf(
            "  evaluate %-8s recall %.3f precision %.3f mean_error_mm %.2f max_error_mm %.2f (tp %d fp %d fn %d)\n",
            cls.c_str(), s.recall(), s.precision(), s.mean_error_m * 1000, s.max_error_m * 1000, s.true_positives,
            s.false_positives, s.false_negatives);
      }
    }
    return 0;
  };
}

}  // namespace vfix::tools
