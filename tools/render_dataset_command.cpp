// vfix render-dataset: a recorded-dataset folder rendered from the simulated world, with ground truth.
#include <unistd.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/core/write_file.hpp"
#include "vfix/perception/dataset.hpp"
#include "vfix/sim/camera_imperfections.hpp"
#include "vfix/sim/povray_camera.hpp"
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
    double frame_interval_s = 0.1;
    std::string renderer = "mujoco";
    sim::StereoRigSpec rig;
    // Wider than the teleoperation world's block (60 x 45 x 30 mm), which the defaults contain.
    std::vector<double> fixture_length{0.045, 0.08}, fixture_width{0.035, 0.06}, fixture_height{0.02, 0.045};
    double head_down_share = 0.5, stamped_share = 0.5;
    double flange_share = 0, socket_cap_share = 0, threaded_share = 0, finish_share = 0;
    std::vector<double> fixture_hole_radius{0.0075, 0.0075}, fixture_hue_deg{229.4, 229.4}, fixture_gloss{1, 1};
    // A real camera's imperfections: none by default (the renderer's clean pixels, as calibrated).
    std::vector<double> blur_px{0, 0}, noise{0, 0};
    std::vector<int> jpeg_quality{0, 0};
    double stereo_error_px = 0, pose_error_mm = 0, pose_error_deg = 0;
    // The scene's variety beyond the teleoperation world's (defaults: that world's).
    std::vector<int> bolt_sizes_mm{8, 12}, distractors{1, 2};
    std::vector<double> bolt_length{0.03, 0.06}, table_contrast{1, 1}, table_gloss{0, 0};
    double lookalike_share = 0;
    int extra_lights = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd =
      app.add_subcommand("render-dataset", "Render a stereo dataset of a random table scene with ground truth");
  cmd->footer(
      "Writes the dataset layout of data/README.md: calib/left.yaml, calib/right.yaml, frames.csv, images/,\n"
      "camera_poses.txt, ground_truth.csv (bolt head top centres and the fixture's hole, base frame, for the parts\n"
      "both cameras see), scene_parts.csv (what each part is: id,class,kind,top_diameter_mm,height_mm,x,y,z;\n"
      "distractors 200 on: their width; x,y,z the top centre), task.yaml (the fixture's size, drawn from\n"
      "--fixture-*, and the bolts' lengths, from --bolt-length), render.txt (the command that\n"
      "made it) and, with --keep-scene, scene/ (the MJCF, meshes and textures). Rendering: MuJoCo through Mesa,\n"
      "no display.\n"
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
  cmd->add_option("--camera-jitter-m", o->jitter_m,
                  "After the first frame, the camera's aim and distance vary by up to this much [m] (keyframes: 0.05)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.2));
  cmd->add_option("--camera-jitter-deg", o->jitter_deg, "... and its tilt and heading by up to this much [deg]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 45.0));
  cmd->add_option("--frame-interval", o->frame_interval_s, "Time between frames' stamps [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.001, 60.0));
  cmd->add_option("--renderer", o->renderer,
                  "mujoco, or povray: an independent ray tracer (Debian's povray, ~10 s a pair) for validation")
      ->capture_default_str()
      ->check(CLI::IsMember({"mujoco", "povray"}));
  cmd->add_option("--format", o->format, "Image files: png, or jpg (quality 95)")
      ->capture_default_str()
      ->check(CLI::IsMember({"png", "jpg"}));
  cmd->add_option("--fixture-length", o->fixture_length, "The fixture block's length: MIN MAX [m]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--fixture-width", o->fixture_width, "... its width (at most its length): MIN MAX [m]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--fixture-height", o->fixture_height, "... its height: MIN MAX [m]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--fixture-hole-radius", o->fixture_hole_radius, "... its hole's radius: MIN MAX [m]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--fixture-hue", o->fixture_hue_deg,
                  "... its paint's hue: MIN MAX [deg] (0 red, 120 green, 240 blue); a range writes the dataset's "
                  "hue band into task.yaml (hue_min, hue_max: the hue drawn +-16 deg, in OpenCV's half degrees)")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--fixture-gloss", o->fixture_gloss, "... its gloss: MIN MAX in 0..1 (1: the shiny default)")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--head-down-share", o->head_down_share,
                  "Share of the bolts standing on their heads, thread up (their reference: the shank end's centre)")
      ->capture_default_str();
  cmd->add_option("--stamped-share", o->stamped_share,
                  "Share of the bolts whose head top carries markings (the others: bare steel)")
      ->capture_default_str();
  cmd->add_option("--flange-share", o->flange_share, "Share of the bolts with a flange head (ISO 4162)")
      ->capture_default_str();
  cmd->add_option("--socket-cap-share", o->socket_cap_share,
                  "Share of the bolts with a socket-cap head (ISO 4762: round, a hexagon socket in its top)")
      ->capture_default_str();
  cmd->add_option("--threaded-share", o->threaded_share,
                  "Share of the bolts with a modelled thread (ISO coarse pitch) along the shank")
      ->capture_default_str();
  cmd->add_option("--finish-share", o->finish_share,
                  "Share of the bolts in a real finish (bright zinc, black oxide, brass or stainless) instead of "
                  "MuJoCo's steel (POV-Ray draws every bolt in one of these)")
      ->capture_default_str();
  cmd->add_flag("--keep-scene", o->keep_scene, "Keep the MJCF, meshes and textures in DIR/scene/");
  cmd->add_option("--bolt-sizes", o->bolt_sizes_mm,
                  "ISO metric bolt sizes drawn from: MIN MAX, of 6 8 10 12 14 16 [mm]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--bolt-length", o->bolt_length, "A bolt's overall length: MIN MAX [m]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--distractors", o->distractors, "How many distractors: MIN MAX")->expected(2)->capture_default_str();
  cmd->add_option("--lookalike-share", o->lookalike_share,
                  "Share of distractors that look like parts: nuts, washers, bolt-sized cylinders, boxes and balls, a "
                  "second blue object (0..1)")
      ->capture_default_str();
  cmd->add_option("--extra-lights", o->extra_lights, "Up to this many lights besides the key light (0..3)")
      ->capture_default_str();
  cmd->add_option("--table-contrast", o->table_contrast,
                  "The table texture's contrast, drawn per dataset: MIN MAX in 0..1 (1: the default speckle, 0: plain)")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--table-gloss", o->table_gloss, "The table's gloss, drawn per dataset: MIN MAX in 0..1 (0: matte)")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--blur-px", o->blur_px, "Gaussian blur of every image, sigma drawn per dataset: MIN MAX [px]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--noise", o->noise, "Gaussian sensor noise, SD drawn per dataset: MIN MAX [8-bit levels]")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--jpeg-quality", o->jpeg_quality,
                  "Every image passes through JPEG at a quality drawn per dataset: MIN MAX in 1..100 (0 0: not)")
      ->expected(2)
      ->capture_default_str();
  cmd->add_option("--stereo-error-px", o->stereo_error_px,
                  "The right camera turned against its calibration, moving the central ray by up to this [px] "
                  "(a good calibration: about 0.2)")
      ->capture_default_str();
  cmd->add_option("--pose-error-mm", o->pose_error_mm,
                  "The left camera up to this far from the pose camera_poses.txt states [mm]")
      ->capture_default_str();
  cmd->add_option("--pose-error-deg", o->pose_error_deg, "... and turned by up to this much [deg]")
      ->capture_default_str();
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
    sim::SceneRandomization randomization;
    randomization.min_fixture_length_m = o->fixture_length[0];
    randomization.max_fixture_length_m = o->fixture_length[1];
    randomization.min_fixture_width_m = o->fixture_width[0];
    randomization.max_fixture_width_m = o->fixture_width[1];
    randomization.min_fixture_height_m = o->fixture_height[0];
    randomization.max_fixture_height_m = o->fixture_height[1];
    randomization.min_fixture_hole_radius_m = o->fixture_hole_radius[0];
    randomization.max_fixture_hole_radius_m = o->fixture_hole_radius[1];
    randomization.min_fixture_hue_deg = o->fixture_hue_deg[0],
    randomization.max_fixture_hue_deg = o->fixture_hue_deg[1];
    randomization.min_fixture_gloss = o->fixture_gloss[0], randomization.max_fixture_gloss = o->fixture_gloss[1];
    randomization.head_down_share = o->head_down_share;
    randomization.stamped_share = o->stamped_share;
    randomization.flange_share = o->flange_share;
    randomization.socket_cap_share = o->socket_cap_share;
    randomization.threaded_share = o->threaded_share;
    randomization.finish_share = o->finish_share;
    randomization.min_bolt_size_mm = o->bolt_sizes_mm[0], randomization.max_bolt_size_mm = o->bolt_sizes_mm[1];
    randomization.min_bolt_length_m = o->bolt_length[0], randomization.max_bolt_length_m = o->bolt_length[1];
    randomization.min_distractors = o->distractors[0], randomization.max_distractors = o->distractors[1];
    randomization.lookalike_share = o->lookalike_share;
    randomization.max_extra_lights = o->extra_lights;
    randomization.min_table_contrast = o->table_contrast[0], randomization.max_table_contrast = o->table_contrast[1];
    randomization.min_table_gloss = o->table_gloss[0], randomization.max_table_gloss = o->table_gloss[1];
    if (!(o->distractors[0] >= 0 && o->distractors[0] <= o->distractors[1] && o->distractors[1] <= 6))
      throw std::runtime_error("render-dataset: --distractors: need 0 <= MIN <= MAX <= 6");
    try {
      randomization.validate();
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(std::string("render-dataset: --fixture-*, --head-down-share, --stamped-share, the head, "
                                           "thread and finish shares, --bolt-*, --lookalike-share, "
                                           "--extra-lights, --table-*: ") +
                               e.what());
    }
    sim::CameraImperfectionRanges imperfect;
    imperfect.blur_sigma_px[0] = o->blur_px[0], imperfect.blur_sigma_px[1] = o->blur_px[1];
    imperfect.noise_sd[0] = o->noise[0], imperfect.noise_sd[1] = o->noise[1];
    imperfect.jpeg_quality[0] = o->jpeg_quality[0], imperfect.jpeg_quality[1] = o->jpeg_quality[1];
    imperfect.stereo_error_px = o->stereo_error_px;
    imperfect.pose_error_m = o->pose_error_mm / 1000.0;
    imperfect.pose_error_rad = o->pose_error_deg * M_PI / 180.0;
    // A generator of their own: the scenes and camera paths of a seed stay what they were.
    std::mt19937 imperfect_rng(o->seed * 2654435761u + 12345u);
    sim::CameraImperfections imperfections;
    try {
      imperfections = imperfect.draw(imperfect_rng, o->rig.calibration().left.K(0, 0));
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(
          std::string("render-dataset: --blur-px, --noise, --jpeg-quality, --stereo-error-px, --pose-error-*: ") +
          e.what());
    }
    o->rig.T_calibrated_right_true_right = imperfections.T_calibrated_right_true_right;
    sim::SimScene scene = sim::random_scene(randomization, rng);
    // The MJCF, meshes and textures go to a scratch folder unless asked for: a dataset stays small.
    // The folder is this process's: two renderings of one seed at once (tests in parallel) must not
    // write, read and remove each other's textures.
    const fs::path scene_dir =
        o->keep_scene
            ? out / "scene"
            : fs::temp_directory_path() / ("vfix_scene_" + std::to_string(o->seed) + "_" + std::to_string(::getpid()));
    const std::string xml =
        sim::write_scene_mjcf(scene, o->rig.width, o->rig.height, o->rig.fovy_deg, scene_dir.string());
    // MuJoCo renders by default; POV-Ray, the independent second renderer, for validation.
    std::unique_ptr<sim::SimStereoCamera> mujoco;
    std::unique_ptr<sim::PovrayStereoCamera> povray;
    if (o->renderer == "povray")
      povray = std::make_unique<sim::PovrayStereoCamera>(scene, o->rig, (scene_dir / "povray").string());
    else
      mujoco = std::make_unique<sim::SimStereoCamera>(xml, o->rig);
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
        if (mujoco) mujoco->set_body_pose("bolt" + std::to_string(b.id), b.T_base_bolt());
        if (povray) povray->set_scene(scene);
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
      // Rendered where the camera truly is; camera_poses.txt says T_base_camera.
      const Eigen::Isometry3d T_base_true_camera = T_base_camera * imperfections.T_stated_true_left;
      cv::Mat left, right;
      if (mujoco) mujoco->render(T_base_true_camera, &left, &right);
      if (povray) povray->render(T_base_true_camera, &left, &right);
      sim::degrade_image(imperfections, imperfect_rng, &left);
      sim::degrade_image(imperfections, imperfect_rng, &right);
      char name[64];
      perception::DatasetFrame frame;
      frame.stamp_s = o->frame_interval_s * k;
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
    {
      // What each part is, for scores by kind (evaluation only, like ground_truth.csv).
      std::ostringstream parts;
      // x,y,z: the top centre in the base frame [m] (where the last frame has it).
      parts << "id,class,kind,top_diameter_mm,height_mm,x,y,z\n";
      const auto at = [](const Eigen::Vector3d& p) {
        return "," + std::to_string(p.x()) + "," + std::to_string(p.y()) + "," + std::to_string(p.z());
      };
      for (const sim::SimBolt& b : scene.bolts)
        parts << b.id << ",bolt," << (b.head_down ? "head_down" : "head_up")
              << (b.head == constraints::BoltShape::Head::kFlange      ? "_flange"
                  : b.head == constraints::BoltShape::Head::kSocketCap ? "_socket_cap"
                                                                       : "")
              << (b.stamped ? "_stamped" : "_plain") << (b.thread_pitch_m > 0 ? "_threaded" : "") << ","
              << 2000 * b.top_radius_m() << "," << 1000 * b.height_m() << at(b.top_centre_base()) << "\n";
      parts << scene.fixture.id << ",fixture,block," << 2000 * scene.fixture.hole_radius_m << ","
            << 1000 * scene.fixture.size_z_m << at(scene.fixture.top_centre_base()) << "\n";
      for (std::size_t i = 0; i < scene.distractors.size(); ++i) {
        const sim::SimDistractor& d = scene.distractors[i];
        const double height = d.shape == sim::SimDistractor::Shape::kSphere ? d.size_m.x() : d.size_m.z();
        parts << 200 + i << ",distractor," << d.kind << "," << 1000 * d.size_m.x() << "," << 1000 * height
              << at(d.p_bottom_base + Eigen::Vector3d(0, 0, height)) << "\n";
      }
      core::write_file_whole((out / "scene_parts.csv").string(), parts.str());
    }
    {
      // What a user knows about their fixture; `vfix detect DIR` reads it when no --task is given.
      // And the bolts' lengths and sizes as their user would know them, with the default task's
      // slack (25-64 mm tall for the default 30-60 mm; top faces 5-25 mm wide for M8-M12: 0.8 of
      // the thinnest shank, 1.2 of the widest head across its corners).
      const double corners_m = 0.001 * (1.5 * 1.155 * o->bolt_sizes_mm[1] + 1.0);   // about ISO 4017's
      const double widest_m = o->bolt_sizes_mm[1] <= 12 ? 0.025 : 1.2 * corners_m;  // the default task's up to M12
      const double narrowest_m = std::min(0.005, 0.0008 * o->bolt_sizes_mm[0]);
      char text[1024];
      std::snprintf(text, sizeof text,
                    "# This dataset's task: the fixture's size and the bolts' lengths and sizes, as their user would\n"
                    "# know them; merged over the default task (data/tasks/default.yaml). vfix detect DIR reads it\n"
                    "# when no --task is given.\n"
                    "perception:\n  fixture_length_m: %.4f\n  fixture_width_m: %.4f\n  fixture_height_m: %.4f\n"
                    "  bolt_min_height_m: %.4f\n  bolt_max_height_m: %.4f\n  bolt_min_head_m: %.4f\n"
                    "  bolt_max_head_m: %.4f\n",
                    scene.fixture.size_x_m, scene.fixture.size_y_m, scene.fixture.size_z_m, o->bolt_length[0] - 0.005,
                    o->bolt_length[1] + 0.004, narrowest_m, widest_m);
      std::string task = text;
      if (o->fixture_hue_deg[0] < o->fixture_hue_deg[1]) {
        // The paint's hue as its user would state it: the drawn hue, give or take 16 degrees.
        const double hue = 0.5 * scene.fixture.hue_deg();  // OpenCV's 8-bit hue: half degrees
        task += "  hue_min: " + std::to_string(std::max(0, static_cast<int>(std::floor(hue - 8)))) +
                "\n  hue_max: " + std::to_string(std::min(180, static_cast<int>(std::ceil(hue + 8)))) + "\n";
      }
      core::write_file_whole((out / "task.yaml").string(), task);
    }
    std::ofstream((out / "render.txt").string())
        << "vfix render-dataset --out " << o->out << " --frames " << o->frames << " --seed " << o->seed << " --size "
        << o->size << " --format " << o->format << " --fovy " << o->rig.fovy_deg << " --baseline " << o->rig.baseline_m
        << " --distance-min " << o->distance_min << " --distance-max " << o->distance_max << " --tilt-max "
        << o->tilt_max_deg << " --camera-jitter-m " << o->jitter_m << " --camera-jitter-deg " << o->jitter_deg
        << " --frame-interval " << o->frame_interval_s << " --renderer " << o->renderer << " --move-bolt-at "
        << o->move_at << " --fixture-length " << o->fixture_length[0] << " " << o->fixture_length[1]
        << " --fixture-width " << o->fixture_width[0] << " " << o->fixture_width[1] << " --fixture-height "
        << o->fixture_height[0] << " " << o->fixture_height[1] << " --head-down-share " << o->head_down_share
        << " --stamped-share " << o->stamped_share << " --fixture-hole-radius " << o->fixture_hole_radius[0] << " "
        << o->fixture_hole_radius[1] << " --fixture-hue " << o->fixture_hue_deg[0] << " " << o->fixture_hue_deg[1]
        << " --fixture-gloss " << o->fixture_gloss[0] << " " << o->fixture_gloss[1] << " --flange-share "
        << o->flange_share << " --socket-cap-share " << o->socket_cap_share << " --threaded-share " << o->threaded_share
        << " --finish-share " << o->finish_share << " --blur-px " << o->blur_px[0] << " " << o->blur_px[1]
        << " --noise " << o->noise[0] << " " << o->noise[1] << " --jpeg-quality " << o->jpeg_quality[0] << " "
        << o->jpeg_quality[1] << " --stereo-error-px " << o->stereo_error_px << " --pose-error-mm " << o->pose_error_mm
        << " --pose-error-deg " << o->pose_error_deg << " --bolt-sizes " << o->bolt_sizes_mm[0] << " "
        << o->bolt_sizes_mm[1] << " --bolt-length " << o->bolt_length[0] << " " << o->bolt_length[1]
        << " --distractors " << o->distractors[0] << " " << o->distractors[1] << " --lookalike-share "
        << o->lookalike_share << " --extra-lights " << o->extra_lights << " --table-contrast " << o->table_contrast[0]
        << " " << o->table_contrast[1] << " --table-gloss " << o->table_gloss[0] << " " << o->table_gloss[1]
        << (o->bag.empty() ? "" : " --bag " + o->bag) << "\n";
    std::printf(
        "render-dataset: %d frames of %dx%d, %zu bolts (%d head down, %d stamped), 1 fixture %.0f x %.0f x %.0f mm, "
        "%zu distractors, table at z = %.3f m, camera %.2f m away, tilted %.1f deg -> %s\n",
        o->frames, o->rig.width, o->rig.height, scene.bolts.size(),
        static_cast<int>(std::count_if(scene.bolts.begin(), scene.bolts.end(), [](auto& b) { return b.head_down; })),
        static_cast<int>(std::count_if(scene.bolts.begin(), scene.bolts.end(), [](auto& b) { return b.stamped; })),
        1000 * scene.fixture.size_x_m, 1000 * scene.fixture.size_y_m, 1000 * scene.fixture.size_z_m,
        scene.distractors.size(), scene.table_height_m, distance, tilt / M_PI * 180.0, o->out.c_str());
    const Eigen::AngleAxisd stereo_error(imperfections.T_calibrated_right_true_right.linear()),
        pose_turn(imperfections.T_stated_true_left.linear());
    std::printf(
        "render-dataset: camera imperfections: blur %.2f px, noise %.1f levels, JPEG quality %d (0: none), right "
        "camera turned %.2f px off its calibration, left camera %.2f mm and %.3f deg off its stated pose\n",
        imperfections.blur_sigma_px, imperfections.noise_sd, imperfections.jpeg_quality,
        stereo_error.angle() * o->rig.calibration().left.K(0, 0),
        1000 * imperfections.T_stated_true_left.translation().norm(), pose_turn.angle() * 180.0 / M_PI);
    return 0;
  };
}

}  // namespace vfix::tools
