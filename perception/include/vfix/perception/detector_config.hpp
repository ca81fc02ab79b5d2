#pragma once
// The `perception:` section of a task file: what the detector looks for and how.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>

#include "vfix/perception/disparity.hpp"

namespace vfix::perception {

struct DetectorConfig {
  DisparityConfig disparity;  ///< num/min disparities are overridden by the depth band below.
  double min_depth_m = 0.2;   ///< The work volume's depth band seen by the camera [m]: it sets the
  double max_depth_m = 1.0;   ///< disparity band f * B / [max, min].
  /// Disparity, cloud, plane and clusters run on images reduced by this factor; each bolt's top
  /// is then measured again at full resolution in a small region with a narrow band.
  int coarse_scale = 2;

  // Table plane and height cut (heights along the table's normal) [m].
  double plane_voxel_m = 0.006;
  double plane_threshold_m = 0.003;
  double max_table_tilt_deg = 20.0;  ///< From the base frame's z (with camera poses).
  double cut_min_m = 0.004, cut_max_m = 0.12;

  // Clusters.
  double voxel_m = 0.003;  ///< Of the coarse clusters (the tops are measured at full resolution).
  double cluster_tolerance_m = 0.005;
  int min_cluster_points = 15;

  // Bolts: standing clusters of this height with a head of this width.
  std::string bolt_class = "bolt";
  double bolt_min_height_m = 0.025, bolt_max_height_m = 0.064;
  /// Largest horizontal extent of the top face: a head's, or a shank end's (M6: 6 mm).
  double bolt_min_head_m = 0.005, bolt_max_head_m = 0.025;
  double bolt_top_slab_m = 0.0012;       ///< Points this close to the top's height are the top face.
  double bolt_shoulder_depth_m = 0.006;  ///< Down to this far below the top, no wider than a head.
  /// ...and at most this much wider than the top face: a hex head's flat top is nearly as wide as
  /// the head (across corners / across flats is 1.155, plus a chamfer; measured 1.00-1.12 on the
  /// rendered bolts), while a ball's cap widens about twice over the same depth (measured 1.6).
  double bolt_max_shoulder_ratio = 1.35;
  /// Share of the top face's image (a disk of its measured size) that must hold a stereo match in
  /// the full-resolution measurement: a stamped head's top is nearly full (0.67-1.0 on the
  /// rendered bolts), a bare shank's end far less (0.15-0.9), a textureless box's top with a few
  /// head-sized matches hardly (0.01-0.07).
  double bolt_min_top_fill = 0.1;
  /// Largest share of its smallest enclosing rectangle a well-filled top face may fill: a bolt's
  /// hexagon fills 0.75 of it and a shank's round end 0.79 (rendered bolts: 0.74-0.85, p5-p95,
  /// with stereo's rounded edges), a box's square or oblong top nearly all of it (0.82-0.95).
  double bolt_max_top_rectangularity = 0.9;

  // The colour-marked fixture: an HSV blob (OpenCV ranges: H 0-180, S and V 0-255), a vertical
  // prism standing on the table, referenced at the centre of its top face.
  std::string fixture_class = "fixture";
  int hue_min = 100, hue_max = 130, saturation_min = 120, value_min = 40;
  /// Pixels of the hue at least this saturated join a region of it they touch: a highlight on
  /// the shiny block washes its colour out towards white.
  int saturation_min_touching = 40;
  /// ... and so do pixels up to this far outside [hue_min, hue_max] (OpenCV hue units, 2 deg
  /// each): where a bright face clips a channel the hue slides (a blue top turns cyan).
  int hue_margin_touching = 10;
  /// The fixture's size as the task states it (what a user knows of their fixture) is the prior:
  /// its top's height is measured twice (the blob's outline matched in both images, and stereo
  /// inside the blob); the stated height stands when either confirms it within what stereo
  /// resolves (fixture_height_resolution_m), a measurement beyond fixture_height_tolerance_m
  /// from it is set aside (stereo saw something else), and what is left replaces it; unstated,
  /// the measurements alone count. The footprint's length and width complete a fixture that the view (or the
  /// self filter) cuts off; unstated, such a fixture is not reported.
  std::optional<double> fixture_height_m;
  std::optional<double> fixture_length_m, fixture_width_m;
  double fixture_height_resolution_m = 0.002, fixture_height_tolerance_m = 0.015;
  int fixture_min_area_px = 400;

  /// Eye-in-hand self filter: points inside this box of the left optical frame (the gripper, which
  /// the camera carries) are dropped, and parts behind it count as hidden, not missed [m].
  /// Empty (min > max, the default): no filter.
  Eigen::Vector3d self_filter_min_camera_m = Eigen::Vector3d::Constant(1.0);
  Eigen::Vector3d self_filter_max_camera_m = Eigen::Vector3d::Constant(-1.0);
  bool has_self_filter() const { return (self_filter_min_camera_m.array() <= self_filter_max_camera_m.array()).all(); }

  /// CAD models by class: parts of that class get a 6-DoF pose by registering the model (its
  /// frame: z up, standing on z = 0) to their points, ICP from an upright guess.
  struct CadModel {
    std::string file;    ///< STL, PLY or OBJ; relative paths are relative to the task file
    double scale = 1.0;  ///< to metres, e.g. 0.001 for millimetres
  };
  std::map<std::string, CadModel> cad_models;

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// Parses the `perception:` section of a task file (absent: the defaults). Unknown keys and bad
/// values are errors naming the file, the line and the key (std::runtime_error).
DetectorConfig parse_detector_config(const std::string& yaml_text, const std::string& source);
DetectorConfig load_detector_config(const std::string& path);

}  // namespace vfix::perception
