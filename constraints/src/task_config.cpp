#include "vfix/constraints/task_config.hpp"

#include "vfix/constraints/task_file.hpp"
#include "vfix/core/yaml_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace vfix::constraints {

const char* to_string(Role role) noexcept {
  switch (role) {
    case Role::kAttract: return "attract";
    case Role::kRepel: return "repel";
    case Role::kNone: break;
  }
  return "none";
}

TaskConfig TaskConfig::defaults() {
  TaskConfig c;
  ClassConfig bolt;
  bolt.free = Role::kAttract;
  bolt.holding = Role::kRepel;
  bolt.graspable = true;
  bolt.profile = c.profile;
  ClassConfig fixture;
  fixture.free = Role::kNone;
  fixture.holding = Role::kAttract;
  fixture.profile = c.profile;
  fixture.exclusion_radius_m = 0.045;  // the 60 x 45 mm block's half diagonal and some
  c.classes = {{"bolt", bolt}, {"fixture", fixture}};
  return c;
}

void TaskConfig::validate() const {
  auto positive = [](double v, const char* name, bool allow_zero) {
    if (!std::isfinite(v) || v < 0.0 || (!allow_zero && v == 0.0)) {
      throw std::invalid_argument(std::string("task: fixtures.") + name + " must be finite and " +
                                  (allow_zero ? ">= 0" : "> 0") + ", got " + std::to_string(v));
    }
  };
  positive(saturation_N, "saturation_N", false);
  positive(capture_radius_m, "capture_radius_m", true);
  positive(blend_time_s, "blend_time_s", true);
  positive(tool_radius_m, "tool_radius_m", true);
  profile.validate("task: fixtures.profile");
  for (const auto& [name, cls] : classes) {
    cls.profile.validate(("task: fixtures.classes." + name).c_str());
    if (!std::isfinite(cls.exclusion_radius_m) || cls.exclusion_radius_m < 0) {
      throw std::invalid_argument("task: fixtures.classes." + name + ".exclusion_radius_m must be finite and >= 0");
    }
  }
  occupancy.profile.validate("task: fixtures.occupancy");
  positive(occupancy.exclusion_radius_m, "occupancy.exclusion_radius_m", true);
  positive(occupancy.exclusion_above_m, "occupancy.exclusion_above_m", true);
  positive(occupancy.cell_m, "occupancy.cell_m", false);
}

const ClassConfig& TaskConfig::class_config(const std::string& class_name) const {
  auto it = classes.find(class_name);
  if (it != classes.end()) return it->second;
  std::string known;
  for (const auto& kv : classes) known += (known.empty() ? "" : ", ") + kv.first;
  throw std::invalid_argument("class '" + class_name + "' is not in the task file (known classes: " + known + ")");
}

namespace {

struct Reader {
  std::string source;

  std::string location(const YAML::Node& node) const {
    std::ostringstream os;
    os << source;
    if (node.Mark().line >= 0) os << ":" << node.Mark().line + 1;
    os << ": ";
    return os.str();
  }

  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& msg) const {
    throw std::runtime_error(location(node) + key + ": " + msg);
  }

  void expect_keys(const YAML::Node& map, const std::string& where, const std::set<std::string>& allowed) const {
    if (!map.IsMap()) fail(map, where, "expected a mapping");
    for (const auto& kv : map) {
      const auto key = kv.first.as<std::string>();
      if (!allowed.count(key)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(kv.first, where + "." + key, "unknown key (expected one of: " + list + ")");
      }
    }
  }

  void number(const YAML::Node& map, const char* key, const std::string& where, double* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    try {
      *out = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(n, where + "." + key, "expected a number");
    }
    if (!std::isfinite(*out)) fail(n, where + "." + key, "expected a finite number");
  }

  void boolean(const YAML::Node& map, const char* key, const std::string& where, bool* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    try {
      *out = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(n, where + "." + key, "expected true or false");
    }
  }

  void role(const YAML::Node& map, const char* key, const std::string& where, Role* out) const {
    const YAML::Node n = map[key];
    if (!n) return;
    const auto s = n.as<std::string>();
    if (s == "attract")
      *out = Role::kAttract;
    else if (s == "repel")
      *out = Role::kRepel;
    else if (s == "none")
      *out = Role::kNone;
    else
      fail(n, where + "." + key, "expected attract, repel or none, got '" + s + "'");
  }

  void profile(const YAML::Node& map, const std::string& where, ExponentialProfile* p) const {
    number(map, "gain_N", where, &p->gain_N);
    number(map, "length_m", where, &p->length_m);
    number(map, "core_radius_m", where, &p->core_radius_m);
    number(map, "range_m", where, &p->range_m);
    try {
      p->validate(where.c_str());
    } catch (const std::invalid_argument& e) {  // the message already names `where` and the field
      throw std::runtime_error(location(map) + e.what());
    }
  }
};

}  // namespace

TaskConfig parse_task_config(const std::string& yaml_text, const std::string& source) {
  const YAML::Node root = core::parse_yaml_strictly(yaml_text, source, task_file_sections());
  TaskConfig c = TaskConfig::defaults();
  if (!root || root.IsNull()) return c;
  const Reader r{source};
  if (!root.IsMap()) r.fail(root, "(top level)", "expected a mapping of sections");
  const YAML::Node fx = root["fixtures"];
  if (!fx) return c;
  r.expect_keys(fx, "fixtures",
                {"saturation_N", "capture_radius_m", "blend_time_s", "tool_radius_m", "goal_attracts_held_end",
                 "profile", "classes", "occupancy"});
  r.number(fx, "saturation_N", "fixtures", &c.saturation_N);
  r.number(fx, "capture_radius_m", "fixtures", &c.capture_radius_m);
  r.number(fx, "blend_time_s", "fixtures", &c.blend_time_s);
  r.number(fx, "tool_radius_m", "fixtures", &c.tool_radius_m);
  r.boolean(fx, "goal_attracts_held_end", "fixtures", &c.goal_attracts_held_end);
  if (const YAML::Node p = fx["profile"]) {
    r.expect_keys(p, "fixtures.profile", {"gain_N", "length_m", "core_radius_m", "range_m"});
    r.profile(p, "fixtures.profile", &c.profile);
  }
  // Classes inherit the (possibly overridden) default profile; a `classes` map replaces the default classes.
  for (auto& kv : c.classes) kv.second.profile = c.profile;
  if (const YAML::Node classes = fx["classes"]) {
    if (!classes.IsMap() || classes.size() == 0) r.fail(classes, "fixtures.classes", "expected a non-empty mapping");
    c.classes.clear();
    for (const auto& kv : classes) {
      const auto name = kv.first.as<std::string>();
      const std::string where = "fixtures.classes." + name;
      r.expect_keys(kv.second, where,
                    {"free", "holding", "graspable", "gain_N", "length_m", "core_radius_m", "range_m",
                     "exclusion_radius_m", "attract_to"});
      ClassConfig cls;
      cls.profile = c.profile;
      r.role(kv.second, "free", where, &cls.free);
      r.role(kv.second, "holding", where, &cls.holding);
      r.boolean(kv.second, "graspable", where, &cls.graspable);
      r.number(kv.second, "exclusion_radius_m", where, &cls.exclusion_radius_m);
      if (const YAML::Node a = kv.second["attract_to"]) {
        const auto s = a.as<std::string>();
        if (s == "point")
          cls.attract_to = AttractTo::kPoint;
        else if (s == "axis")
          cls.attract_to = AttractTo::kAxis;
        else
          r.fail(a, where + ".attract_to", "expected point or axis, got '" + s + "'");
      }
      r.profile(kv.second, where, &cls.profile);
      c.classes[name] = cls;
    }
  }
  if (const YAML::Node occ = fx["occupancy"]) {
    const std::string where = "fixtures.occupancy";
    r.expect_keys(occ, where,
                  {"enabled", "gain_N", "length_m", "core_radius_m", "range_m", "exclusion_radius_m",
                   "exclusion_above_m", "cell_m"});
    r.boolean(occ, "enabled", where, &c.occupancy.enabled);
    r.profile(occ, where, &c.occupancy.profile);
    r.number(occ, "exclusion_radius_m", where, &c.occupancy.exclusion_radius_m);
    r.number(occ, "exclusion_above_m", where, &c.occupancy.exclusion_above_m);
    r.number(occ, "cell_m", where, &c.occupancy.cell_m);
  }
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(source + ": " + e.what());
  }
  return c;
}

TaskConfig load_task_config(const std::string& path) { return parse_task_config(core::read_text_file(path), path); }

}  // namespace vfix::constraints
