// vfix render-dataset: a recorded-dataset folder rendered from the simulated world, with ground truth.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/sim/scene.hpp"
#include "vfix/sim/stereo_camera.hpp"
#include "vfix/sim/world.hpp"
#if VFIX_HAVE_ROS
#include "vfix/ros/stereo_bag.hpp"
#endif

namespace vfix::tools {

std::function<int()> add_render_dataset_command(CLI::App& app) {
  struct Options {
    std::string out, size = "1292x964", format = "png", bag;
    int frames = 3, move_at = -1;
    bool keep_scene = false;
    unsigned seed = 1;
    double distance_min = 0.3, distance_max = 0.7, tilt_max_deg = 30.0, jitter_m = 0.01, jitter_deg = 2.0;
    sim::StereoRigSpec rig;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("render-dataset", "Render a stereo dataset of a random table scene with ground truth");
  cmd->footer(
      "Writes the dataset layout of data/README.md: calib/left.yaml, calib/right.yaml, frames.csv, images/,\n"
      "camera_poses.txt, ground_truth.csv (bolt head top centres and the fixture's hole, base frame, for the parts\n"
      "both cameras see), render.txt (the command that made it) and, with --keep-scene, scene/ (the MJCF, meshes\n"
      "and textures). Rendering: MuJoCo through Mesa, no display.\n"
      "--bag FILE.bag also writes the sequence as a ROS 1 bag: bgr8 images and CameraInfo on /stereo/{left,right}/\n"
      "{image_raw,camera_info}, /tf base_link -> tool0 and /tf_static tool0 -> left_camera_optical_frame (the\n"
      "simulated arm's hand-eye); the bag's stamps are the folder's plus 1 s (ROS time 0 means 'unset').");
  cmd->add_option("--out", o->out, "Output folder")->required();
  cmd->add_option("--frames", o->frames, "Number of frames")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--seed", o->seed, "Seed of the scene, camera and motion")->capture_default_str();
  cmd->add_option("--size", o->size, "Image size WIDTHxHEIGHT")->capture_default_str();
  cmd->add_option("--fovy", o->rig.fovy_deg, "Vertical field of view [deg]")->capture_default_str();
  cmd->add_option("--baseline", o->rig.baseline_m, "Stereo baseline [m]")->capture_default_str();
  cmd->add_option("--distance-min", o->distance_min, "Camera distance to the table centre, least [m]")
      ->capture_default_str();
  cmd->add_option("--distance-max", o->distance_max, "... most [m]")->capture_default_str();
  cmd->add_option("--tilt-max", o->tilt_max_deg, "Largest tilt of the optical axis from vertical [deg]")
      ->capture_default_str();
  cmd->add_option("--format", o->format, "Image files: png, or jpg (quality 95)")
      ->capture_default_str()
      ->check(CLI::IsMember({"png", "jpg"}));
  cmd->add_flag("--keep-scene", o->keep_scene, "Keep the MJCF, meshes and textures in DIR/scene/");
  cmd->add_option("--bag", o->bag, "Also write the sequence as a ROS 1 bag (FILE.bag)");
  cmd->add_option("--move-bolt-at", o->move_at, "Frame at which one bolt is moved elsewhere (-1: never)")
      ->capture_default_str();
  return [o]() {
    char tail = 0;
    if (std::sscanf(o->size.c_str(), "%dx%d%c", &o->rig.width, &o->rig.height, &tail) != 2 || o->rig.width < 64 ||
        o->rig.height < 64) {
      throw std::runtime_error("render-dataset: --size " + o->size + ": expected WIDTHxHEIGHT, e.g. 1292x964");
    }
    if (!(o->distance_min > 0 && o->distance_min <= o->distance_max)) {
      throw std::runtime_error("render-dataset: need 0 < --distance-min <= --distance-max");
    }
#if !VFIX_HAVE_ROS
    if (!o->bag.empty())
      throw std::runtime_error(
          "render-dataset: --bag: this vfix was built without ROS (scripts/install-deps.sh "
          "installs ROS 1; CMake option VFIX_ROS)");
#endif
    namespace fs = std::filesystem;
    const fs::path out(o->out);
    fs::create_directories(out / "calib");
    fs::create_directories(out / "images");
    std::mt19937 rng(o->seed);
    auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
    const sim::SceneRandomization randomization;
    sim::SimScene scene = sim::random_scene(randomization, rng);
    // The MJCF, meshes and textures go to a scratch folder unless asked for: a dataset stays small.
    const fs::path scene_dir =
        o->keep_scene ? out / "scene" : fs::temp_directory_path() / ("vfix_scene_" + std::to_string(o->seed));
    const std::string xml =
        sim::write_scene_mjcf(scene, o->rig.width, o->rig.height, o->rig.fovy_deg, scene_dir.string());
    sim::SimStereoCamera camera(xml, o->rig);
    const auto calib = o->rig.calibration();
    perception::write_ros_camera_info(calib.left, (out / "calib" / "left.yaml").string());
    perception::write_ros_camera_info(calib.right, (out / "calib" / "right.yaml").string());

    const Eigen::Vector3d target(scene.table_centre_xy.x(), scene.table_centre_xy.y(), scene.table_height_m);
    const double distance = uniform(o->distance_min, o->distance_max);
    const double tilt = uniform(0.0, o->tilt_max_deg) * M_PI / 180.0;
    const double yaw = uniform(-0.5, 0.5);
    std::vector<perception::DatasetFrame> frames;
    std::vector<perception::GroundTruthPart> truth;
    for (int k = 0; k < o->frames; ++k) {
      if (k == o->move_at && !scene.bolts.empty()) {
        if (!sim::relocate_bolt(&scene, 0, randomization, rng))
          throw std::runtime_error("render-dataset: no room to move a bolt");
        const sim::SimBolt& b = scene.bolts[0];
        camera.set_body_pose("bolt" + std::to_string(b.id), Eigen::Translation3d(b.p_bottom_base) *
                                                                Eigen::AngleAxisd(b.yaw_rad, Eigen::Vector3d::UnitZ()));
      }
      // The eye-in-hand camera moves a little between frames.
      const double j = k == 0 ? 0.0 : 1.0;
      const Eigen::Vector3d aim =
          target + j * Eigen::Vector3d(uniform(-o->jitter_m, o->jitter_m), uniform(-o->jitter_m, o->jitter_m), 0);
      const double deg = M_PI / 180.0;
      const Eigen::Isometry3d T_base_camera =
          sim::look_at_from_above(aim, distance + j * uniform(-o->jitter_m, o->jitter_m),
                                  std::max(0.0, tilt + j * uniform(-o->jitter_deg, o->jitter_deg) * deg),
                                  yaw + j * uniform(-o->jitter_deg, o->jitter_deg) * deg);
      cv::Mat left, right;
      camera.render(T_base_camera, &left, &right);
      char name[64];
      perception::DatasetFrame frame;
      frame.stamp_s = 0.1 * k;
      std::snprintf(name, sizeof name, "left_%06d.%s", k, o->format.c_str());
      frame.left_path = (out / "images" / name).string();
      std::snprintf(name, sizeof name, "right_%06d.%s", k, o->format.c_str());
      frame.right_path = (out / "images" / name).string();
      const std::vector<int> params{cv::IMWRITE_JPEG_QUALITY, 95};
      if (!cv::imwrite(frame.left_path, left, params) || !cv::imwrite(frame.right_path, right, params)) {
        throw std::runtime_error("render-dataset: cannot write images into " + (out / "images").string());
      }
      frame.T_base_camera = T_base_camera;
      frames.push_back(frame);
      const auto seen = sim::ground_truth_in_view(scene, o->rig, T_base_camera, frame.stamp_s);
      truth.insert(truth.end(), seen.begin(), seen.end());
      std::cerr << "\rrender-dataset: frame " << k + 1 << "/" << o->frames << std::flush;
    }
    std::cerr << '\n';
    perception::write_frames_csv((out / "frames.csv").string(), frames, out.string());
    perception::write_camera_poses((out / "camera_poses.txt").string(), frames);
    perception::write_ground_truth((out / "ground_truth.csv").string(), truth);
    if (!o->keep_scene) fs::remove_all(scene_dir);
#if VFIX_HAVE_ROS
    if (!o->bag.empty()) {
      ros_bridge::DatasetBagOptions bag_options;
      bag_options.T_tool_camera = sim::SimWorldConfig::default_hand_eye();
      ros_bridge::write_dataset_bag(perception::load_dataset(o->out), o->bag, bag_options);
      std::fprintf(stderr, "render-dataset: wrote %s\n", o->bag.c_str());
    }
#endif
    std::ofstream((out / "render.txt").string())
        << "vfix render-dataset --out " << o->out << " --frames " << o->frames << " --seed " << o->seed << " --size "
        << o->size << " --format " << o->format << " --fovy " << o->rig.fovy_deg << " --baseline " << o->rig.baseline_m
        << " --distance-min " << o->distance_min << " --distance-max " << o->distance_max << " --tilt-max "
        << o->tilt_max_deg << " --move-bolt-at " << o->move_at << (o->bag.empty() ? "" : " --bag " + o->bag) << "\n";
    std::printf(
        "render-dataset: %d frames of %dx%d, %zu bolts, 1 fixture, %zu distractors, table at z = %.3f m, "
        "camera %.2f m away, tilted %.1f deg -> %s\n",
        o->frames, o->rig.width, o->rig.height, scene.bolts.size(), scene.distractors.size(), scene.table_height_m,
        distance, tilt / M_PI * 180.0, o->out.c_str());
    return 0;
  };
}

}  // namespace vfix::tools
