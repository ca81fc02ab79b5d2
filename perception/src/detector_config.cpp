#include "vfix/perception/detector_config.hpp"

#include "vfix/constraints/task_file.hpp"
#include "vfix/core/yaml_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vfix::perception {

void DetectorConfig::validate() const {
  disparity.validate();
  auto fail = [](const std::string& m) { throw std::invalid_argument("perception: " + m); };
  if (!(min_depth_m > 0 && min_depth_m < max_depth_m)) fail("need 0 < min_depth_m < max_depth_m");
  if (coarse_scale < 1 || coarse_scale > 4) fail("coarse_scale must be 1..4");
  if (!(plane_voxel_m > 0 && plane_threshold_m > 0)) fail("plane_voxel_m and plane_threshold_m must be > 0");
  if (!(cut_min_m >= 0 && cut_min_m < cut_max_m)) fail("need 0 <= cut_min_m < cut_max_m");
  if (!(voxel_m > 0 && cluster_tolerance_m > voxel_m)) fail("need 0 < voxel_m < cluster_tolerance_m");
  if (min_cluster_points < 1) fail("min_cluster_points must be >= 1");
  if (!(bolt_min_height_m > 0 && bolt_min_height_m < bolt_max_height_m))
    fail("need 0 < bolt_min_height_m < bolt_max_height_m");
  if (!(bolt_min_head_m > 0 && bolt_min_head_m < bolt_max_head_m)) fail("need 0 < bolt_min_head_m < bolt_max_head_m");
  if (!(bolt_top_slab_m > 0 && bolt_shoulder_depth_m > bolt_top_slab_m))
    fail("need 0 < bolt_top_slab_m < bolt_shoulder_depth_m");
  if (!(bolt_min_top_fill >= 0 && bolt_min_top_fill <= 1)) fail("bolt_min_top_fill must be in [0, 1]");
  if (!(bolt_max_top_rectangularity > 0 && bolt_max_top_rectangularity <= 1))
    fail("bolt_max_top_rectangularity must be in (0, 1]");
  if (!(bolt_max_shoulder_ratio >= 1.0)) fail("bolt_max_shoulder_ratio must be >= 1 (the shoulder includes the top)");
  if (hue_min < 0 || hue_max > 180 || hue_min > hue_max) fail("need 0 <= hue_min <= hue_max <= 180");
  if (saturation_min < 0 || saturation_min > 255 || value_min < 0 || value_min > 255)
    fail("saturation_min, value_min: 0..255");
  if (saturation_min_touching < 0 || saturation_min_touching > saturation_min)
    fail("need 0 <= saturation_min_touching <= saturation_min");
  if (hue_margin_touching < 0 || hue_margin_touching > 45) fail("hue_margin_touching must be in [0, 45]");
  if (fixture_height_m && !(*fixture_height_m > 0)) fail("fixture_height_m must be > 0");
  if (fixture_length_m.has_value() != fixture_width_m.has_value())
    fail("fixture_length_m and fixture_width_m: give both (the footprint's size) or neither");
  if (fixture_length_m && !(*fixture_width_m > 0 && *fixture_width_m <= *fixture_length_m))
    fail("need 0 < fixture_width_m <= fixture_length_m");
  if (!(fixture_height_resolution_m >= 0 && fixture_height_resolution_m <= fixture_height_tolerance_m))
    fail("need 0 <= fixture_height_resolution_m <= fixture_height_tolerance_m");
  if (bolt_class.empty() || fixture_class.empty()) fail("class names must not be empty");
}

namespace {

struct Reader {
  std::string source;
  std::string where(const YAML::Node& n) const {
    return source + (n.Mark().line >= 0 ? ":" + std::to_string(n.Mark().line + 1) : std::string()) + ": ";
  }
  template <class T>
  void get(const YAML::Node& map, const char* key, std::optional<T>* out) const {
    if (!map[key]) return;
    T value{};
    get(map, key, &value);
    *out = value;
  }
  template <class T>
  void get(const YAML::Node& map, const char* key, T* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    try {
      *out = n.as<T>();
    } catch (const YAML::Exception&) {
      throw std::runtime_error(where(n) + "perception." + key + ": expected a " +
                               (std::is_same<T, std::string>::value ? "string"
                                : std::is_integral<T>::value        ? "whole number"
                                                                    : "number"));
    }
  }
};

}  // namespace

DetectorConfig parse_detector_config(const std::string& yaml_text, const std::string& source) {
  const YAML::Node root = core::parse_yaml_strictly(yaml_text, source, constraints::task_file_sections());
  DetectorConfig c;
  if (!root || root.IsNull() || !root["perception"]) return c;
  const YAML::Node p = root["perception"];
  const Reader r{source};
  if (!p.IsMap()) throw std::runtime_error(r.where(p) + "perception: expected a mapping");
  const std::set<std::string> keys{"algorithm",
                                   "block_size",
                                   "uniqueness_ratio",
                                   "speckle_window",
                                   "speckle_range",
                                   "max_lr_difference",
                                   "min_depth_m",
                                   "max_depth_m",
                                   "coarse_scale",
                                   "plane_voxel_m",
                                   "plane_threshold_m",
                                   "max_table_tilt_deg",
                                   "cut_min_m",
                                   "cut_max_m",
                                   "voxel_m",
                                   "cluster_tolerance_m",
                                   "min_cluster_points",
                                   "bolt_class",
                                   "bolt_min_height_m",
                                   "bolt_max_height_m",
                                   "bolt_min_head_m",
                                   "bolt_max_head_m",
                                   "bolt_top_slab_m",
                                   "bolt_shoulder_depth_m",
                                   "bolt_max_shoulder_ratio",
                                   "bolt_min_top_fill",
                                   "bolt_max_top_rectangularity",
                                   "fixture_class",
                                   "hue_min",
                                   "hue_max",
                                   "saturation_min",
                                   "value_min",
                                   "saturation_min_touching",
                                   "hue_margin_touching",
                                   "fixture_height_m",
                                   "fixture_length_m",
                                   "fixture_width_m",
                                   "fixture_height_resolution_m",
                                   "fixture_height_tolerance_m",
                                   "fixture_min_area_px",
                                   "cad_models",
                                   "self_filter_camera_m"};
  for (const auto& kv : p) {
    const auto key = kv.first.as<std::string>();
    if (!keys.count(key)) throw std::runtime_error(r.where(kv.first) + "perception." + key + ": unknown key");
  }
  std::string algorithm = to_string(c.disparity.algorithm);
  r.get(p, "algorithm", &algorithm);
  try {
    c.disparity.algorithm = parse_stereo_algorithm(algorithm);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(r.where(p["algorithm"]) + "perception.algorithm: " + e.what());
  }
  r.get(p, "block_size", &c.disparity.block_size);
  r.get(p, "uniqueness_ratio", &c.disparity.uniqueness_ratio);
  r.get(p, "speckle_window", &c.disparity.speckle_window);
  r.get(p, "speckle_range", &c.disparity.speckle_range);
  r.get(p, "max_lr_difference", &c.disparity.max_lr_difference);
  r.get(p, "min_depth_m", &c.min_depth_m);
  r.get(p, "max_depth_m", &c.max_depth_m);
  r.get(p, "coarse_scale", &c.coarse_scale);
  r.get(p, "plane_voxel_m", &c.plane_voxel_m);
  r.get(p, "plane_threshold_m", &c.plane_threshold_m);
  r.get(p, "max_table_tilt_deg", &c.max_table_tilt_deg);
  r.get(p, "cut_min_m", &c.cut_min_m);
  r.get(p, "cut_max_m", &c.cut_max_m);
  r.get(p, "voxel_m", &c.voxel_m);
  r.get(p, "cluster_tolerance_m", &c.cluster_tolerance_m);
  r.get(p, "min_cluster_points", &c.min_cluster_points);
  r.get(p, "bolt_class", &c.bolt_class);
  r.get(p, "bolt_min_height_m", &c.bolt_min_height_m);
  r.get(p, "bolt_max_height_m", &c.bolt_max_height_m);
  r.get(p, "bolt_min_head_m", &c.bolt_min_head_m);
  r.get(p, "bolt_max_head_m", &c.bolt_max_head_m);
  r.get(p, "bolt_top_slab_m", &c.bolt_top_slab_m);
  r.get(p, "bolt_shoulder_depth_m", &c.bolt_shoulder_depth_m);
  r.get(p, "bolt_max_shoulder_ratio", &c.bolt_max_shoulder_ratio);
  r.get(p, "bolt_min_top_fill", &c.bolt_min_top_fill);
  r.get(p, "bolt_max_top_rectangularity", &c.bolt_max_top_rectangularity);
  r.get(p, "fixture_class", &c.fixture_class);
  r.get(p, "hue_min", &c.hue_min);
  r.get(p, "hue_max", &c.hue_max);
  r.get(p, "saturation_min", &c.saturation_min);
  r.get(p, "value_min", &c.value_min);
  r.get(p, "saturation_min_touching", &c.saturation_min_touching);
  r.get(p, "hue_margin_touching", &c.hue_margin_touching);
  r.get(p, "fixture_height_m", &c.fixture_height_m);
  r.get(p, "fixture_length_m", &c.fixture_length_m);
  r.get(p, "fixture_width_m", &c.fixture_width_m);
  r.get(p, "fixture_height_resolution_m", &c.fixture_height_resolution_m);
  r.get(p, "fixture_height_tolerance_m", &c.fixture_height_tolerance_m);
  r.get(p, "fixture_min_area_px", &c.fixture_min_area_px);
  if (const YAML::Node box = p["self_filter_camera_m"]) {
    const char* expected =
        "perception.self_filter_camera_m: expected {min: [x, y, z], max: [x, y, z]} (left optical frame, m)";
    if (!box.IsMap() || !box["min"] || !box["max"] || box.size() != 2)
      throw std::runtime_error(r.where(box) + expected);
    for (const char* end : {"min", "max"}) {
      const YAML::Node v = box[end];
      if (!v.IsSequence() || v.size() != 3) throw std::runtime_error(r.where(v) + expected);
      Eigen::Vector3d& out = std::string(end) == "min" ? c.self_filter_min_camera_m : c.self_filter_max_camera_m;
      for (int k = 0; k < 3; ++k) {
        try {
          out[k] = v[k].as<double>();
        } catch (const YAML::Exception&) {
          throw std::runtime_error(r.where(v[k]) + expected);
        }
      }
    }
    if (!c.has_self_filter())
      throw std::runtime_error(r.where(box) + "perception.self_filter_camera_m: min must not exceed max");
  }
  if (const YAML::Node models = p["cad_models"]) {
    if (!models.IsMap())
      throw std::runtime_error(r.where(models) + "perception.cad_models: expected class: {file, scale}");
    const std::filesystem::path base = std::filesystem::path(source).parent_path();
    for (const auto& kv : models) {
      const auto cls = kv.first.as<std::string>();
      const std::string where = "perception.cad_models." + cls;
      if (!kv.second.IsMap() || !kv.second["file"])
        throw std::runtime_error(r.where(kv.second) + where + ": expected {file, scale}");
      for (const auto& field : kv.second) {
        const auto key = field.first.as<std::string>();
        if (key != "file" && key != "scale")
          throw std::runtime_error(r.where(field.first) + where + "." + key + ": unknown key");
      }
      DetectorConfig::CadModel m;
      m.file = kv.second["file"].as<std::string>();
      if (std::filesystem::path(m.file).is_relative()) m.file = (base / m.file).string();
      if (kv.second["scale"]) m.scale = kv.second["scale"].as<double>();
      if (!std::filesystem::exists(m.file))
        throw std::runtime_error(r.where(kv.second["file"]) + where + ".file: " + m.file + " does not exist");
      if (!(m.scale > 0)) throw std::runtime_error(r.where(kv.second) + where + ".scale: must be > 0");
      c.cad_models[cls] = m;
    }
  }
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  return c;
}

DetectorConfig load_detector_config(const std::string& path) {
  return parse_detector_config(core::read_text_file(path), path);
}

}  // namespace vfix::perception
