#pragma once
// The task's table scene for the simulated world: drawn at random, written as MuJoCo MJCF, with
// its ground truth. Base frame: REP 103 (x forward, y left, z up), metres.

#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

#include "vfix/constraints/mesh_shapes.hpp"

namespace vfix::sim {

struct SimBolt {
  int id = 0;
  Eigen::Vector3d p_bottom_base = Eigen::Vector3d::Zero();  ///< Centre of what it stands on, on the table.
  double yaw_rad = 0;
  /// head_width_m: a hexagon's width across flats (kHex, kFlange), a round head's diameter
  /// (kSocketCap); head_height_m includes a flange.
  double shank_radius_m = 0.005, shank_length_m = 0.04, head_width_m = 0.017, head_height_m = 0.0064;
  constraints::BoltShape::Head head = constraints::BoltShape::Head::kHex;
  bool head_down = false;     ///< Standing on its head, thread up (as it ends in the fixture).
  bool stamped = true;        ///< The head's top carries markings (a texture); a plain head is bare steel.
  double thread_pitch_m = 0;  ///< A modelled ISO thread of this pitch along the shank; 0: smooth.
  /// The finish: kSteel (MuJoCo's one material, the teleoperation world's) or a real bolt's.
  enum class Finish { kSteel, kBrightZinc, kBlackOxide, kBrass, kStainless } finish = Finish::kSteel;
  /// The mesh's shape: the head's sizes by ISO 4017 (hex), 4162 (flange) and 4762 (socket cap).
  constraints::BoltShape shape() const;
  /// The radius of the circle around its widest part (a hexagon's corners, a flange, a round head) [m].
  double outline_radius_m() const;
  double height_m() const { return shank_length_m + head_height_m; }
  /// The bolt's reference point: the centre of its top face, the head's top or, head down, the
  /// shank's end.
  Eigen::Vector3d top_centre_base() const { return p_bottom_base + Eigen::Vector3d(0, 0, height_m()); }
  /// The radius of that top face (across flats / 2 of a head) [m].
  double top_radius_m() const { return head_down ? shank_radius_m : 0.5 * head_width_m; }
  /// The pose of the bolt's own frame (origin at the shank's end, z along the axis to the head).
  Eigen::Isometry3d T_base_bolt() const;
};

/// The shiny blue fixture block with a blind hole in the centre of its top face.
struct SimFixture {
  int id = 0;
  Eigen::Vector3d p_bottom_base = Eigen::Vector3d::Zero();  ///< Centre of its bottom face.
  double yaw_rad = 0;
  double size_x_m = 0.06, size_y_m = 0.045, size_z_m = 0.03, hole_radius_m = 0.0075, hole_depth_m = 0.02;
  Eigen::Vector3d rgb = Eigen::Vector3d(0.06, 0.2, 0.85);  ///< Its paint (linear 0..1).
  double gloss = 1.0;  ///< 1: the shiny block of the teleoperation world; towards 0: satin, then matte.
  /// The paint's hue [deg, 0..360) (HSV; 0 red, 120 green, 240 blue).
  double hue_deg() const;
  Eigen::Vector3d top_centre_base() const { return p_bottom_base + Eigen::Vector3d(0, 0, size_z_m); }
};

/// Objects that are neither bolts nor the fixture (a tall box, a can, a ball... and, as
/// look-alikes, nuts, washers, bolt-sized cylinders, boxes and balls, a second blue object).
struct SimDistractor {
  /// kRing: a nut (sides 6) or a washer (sides 0: round) with a through hole.
  enum class Shape { kBox, kCylinder, kSphere, kRing } shape = Shape::kBox;
  std::string kind = "box";  ///< What it is, for scores by kind (scene_parts.csv).
  int sides = 0;             ///< kRing: 6 (a nut, size_m.x across flats) or 0 (round, size_m.x across).
  double hole_radius_m = 0;  ///< kRing.
  bool metallic = false;     ///< Bare steel (as the bolts), not a painted, textured object.
  Eigen::Vector3d p_bottom_base = Eigen::Vector3d::Zero();
  double yaw_rad = 0;
  Eigen::Vector3d size_m =
      Eigen::Vector3d::Constant(0.03);  ///< Box: full sizes; cylinder: (2r, 2r, h); sphere: (2r, ., .).
  Eigen::Vector4d rgba = Eigen::Vector4d(0.8, 0.2, 0.2, 1);
};

struct SimScene {
  double table_height_m = 0.0;  ///< z of the table top in the base frame.
  Eigen::Vector2d table_centre_xy = Eigen::Vector2d(0.5, 0.0);
  static constexpr double kTableHalfWidthM = 0.5;  ///< The table top: a square this far each way of its centre.
  std::vector<SimBolt> bolts;
  SimFixture fixture;
  std::vector<SimDistractor> distractors;
  Eigen::Vector3d light_dir = Eigen::Vector3d(0.2, 0.1, -1.0);
  double light_intensity = 0.7;
  unsigned texture_seed = 1;
  /// More lights than the key light, each from its own direction and intensity (highlights and
  /// shadows from several sides).
  std::vector<Eigen::Vector3d> extra_light_dirs;
  std::vector<double> extra_light_intensities;
  /// The table top: how much its texture varies (1: the default speckle; towards 0: plain, little
  /// for the stereo matcher) and how glossy it is (0: matte, 1: mirror-like highlights).
  double table_texture_contrast = 1.0, table_gloss = 0.0;
};

struct SceneRandomization {
  int min_bolts = 3, max_bolts = 5;
  int min_distractors = 1, max_distractors = 2;
  double min_table_height_m = -0.05, max_table_height_m = 0.10;
  double layout_half_x_m = 0.07, layout_half_y_m = 0.09;  ///< Parts stand in this rectangle around the centre.
  /// The fixture block's size, each drawn uniformly from [min, max] (the width at most the
  /// length); equal bounds (the default: the teleoperation world's block) draw nothing, so the
  /// scenes of a seed stay what they were.
  double min_fixture_length_m = 0.06, max_fixture_length_m = 0.06;
  double min_fixture_width_m = 0.045, max_fixture_width_m = 0.045;
  double min_fixture_height_m = 0.03, max_fixture_height_m = 0.03;
  /// Its hole's radius, its paint's hue [deg, 0..360: 0 red, 120 green, 240 blue] at the default
  /// paint's saturation and value, and its gloss (0..1), each drawn likewise (the defaults: the
  /// teleoperation world's 7.5 mm hole in shiny blue, hue 229 deg).
  double min_fixture_hole_radius_m = 0.0075, max_fixture_hole_radius_m = 0.0075;
  double min_fixture_hue_deg = 229.4, max_fixture_hue_deg = 229.4;
  double min_fixture_gloss = 1.0, max_fixture_gloss = 1.0;
  /// Each bolt stands on its head with this probability, and has a stamped head with the other;
  /// 0 or 1 draw nothing (the default, head up and stamped: the teleoperation world's bolts).
  double head_down_share = 0.0, stamped_share = 1.0;
  /// Each bolt has a flange head, or a socket-cap head, with these probabilities (the rest hex); a
  /// modelled thread with threaded_share; one of the four real finishes (bright zinc, black oxide,
  /// brass, stainless) with finish_share, MuJoCo's steel otherwise. 0 draws nothing (the defaults:
  /// the teleoperation world's plain hex bolts).
  double flange_share = 0.0, socket_cap_share = 0.0, threaded_share = 0.0, finish_share = 0.0;
  /// ISO metric sizes drawn from (nominal diameter [mm], of 6, 8, 10, 12, 14, 16; the head's width
  /// and height by ISO 4017) and the bolt's overall length [m]. Defaults: M8-M12, 30-60 mm.
  int min_bolt_size_mm = 8, max_bolt_size_mm = 12;
  double min_bolt_length_m = 0.030, max_bolt_length_m = 0.060;
  /// Each distractor is a look-alike (nut, washer, bolt-sized cylinder, box or ball, a second
  /// blue object) with this probability; 0 (the default) draws nothing.
  double lookalike_share = 0.0;
  /// Lights besides the key light: 0 .. max_extra_lights, drawn; tables: texture contrast and gloss
  /// drawn uniformly from [min, max]. Equal bounds draw nothing (the defaults: one light, the
  /// default table).
  int max_extra_lights = 0;
  double min_table_contrast = 1.0, max_table_contrast = 1.0, min_table_gloss = 0.0, max_table_gloss = 0.0;
  /// Throws std::invalid_argument naming the bound.
  void validate() const;
};

/// A scene with bolts (M8-M12, 30-60 mm tall by default), the fixture and distractors, none overlapping.
SimScene random_scene(const SceneRandomization& options, std::mt19937& rng);

/// Moves bolt `index` to another free spot of the layout (yaw redrawn); false when none is found.
bool relocate_bolt(SimScene* scene, std::size_t index, const SceneRandomization& options, std::mt19937& rng);

/// What a physics world adds to the rendered scene (see SimWorld).
struct MjcfExtras {
  /// Bolts become free bodies with collision shapes (steel density), the fixture gets collision
  /// boxes around its hole; collision shapes sit in geom group 3, which the cameras do not draw.
  bool dynamic_parts = false;
  std::string worldbody_xml;  ///< Inserted at the end of <worldbody>.
  std::string model_xml;      ///< Inserted after </worldbody> (actuators, sensors, equalities).
  std::string option_xml;     ///< Inserted before <asset> (e.g. <option timestep=.../>).
};

/// Writes DIR/scene.xml (and the meshes and texture it uses) for an offscreen stereo camera of
/// the given image size and vertical field of view; returns the XML's path. The parts are bodies
/// named after them ("bolt<id>", "fixture"); without dynamic parts they are mocap bodies, so a
/// frame can move them without a reload.
std::string write_scene_mjcf(const SimScene& scene, int image_width, int image_height, double fovy_deg,
                             const std::string& dir, const MjcfExtras& extras = {});

/// The pose of a camera optical frame (z forward, x right, y down) at `distance_m` from
/// `target_base`, its optical axis tilted `tilt_rad` from straight down, seen from azimuth `yaw_rad`.
Eigen::Isometry3d look_at_from_above(const Eigen::Vector3d& target_base, double distance_m, double tilt_rad,
                                     double yaw_rad);

}  // namespace vfix::sim
