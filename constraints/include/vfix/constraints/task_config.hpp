#pragma once
// What each class of part does in each task phase, and the fixture parameters: the `fixtures:`
// section of a task file (YAML). docs/constraints.md ("Task file") documents every key and default.

#include <map>
#include <string>

#include "vfix/constraints/profile.hpp"

namespace vfix::constraints {

enum class Role : unsigned char { kNone, kAttract, kRepel };
const char* to_string(Role role) noexcept;

/// What an attracting part pulls towards: its reference point, or the half-line from it down the
/// table's normal (a hole's axis: what is already below the reference point is centred on the
/// axis and never pulled back up).
enum class AttractTo : unsigned char { kPoint, kAxis };

struct ClassConfig {
  Role free = Role::kNone;     ///< Role while the gripper holds nothing.
  Role holding = Role::kNone;  ///< Role while the gripper holds another part (the held part does nothing).
  bool graspable = false;      ///< Closing the gripper near it starts HOLDING(it).
  ExponentialProfile profile;  ///< Point fixtures use it as is; mesh fixtures with core radius 0.
  /// Radius around its parts that the occupancy fixture leaves out [m]; 0: occupancy's default.
  /// A part wider than a bolt (the fixture block) needs more.
  double exclusion_radius_m = 0.0;
  AttractTo attract_to = AttractTo::kPoint;  ///< Of its attracting role (needs the table plane; else a point).
};

struct OccupancyConfig {
  bool enabled = true;
  /// Repulsion from occupied space that is no known part; no core (the tool never rests on it).
  ExponentialProfile profile{2.0, 0.01, 0.0, 0.04};
  double exclusion_radius_m = 0.03;  ///< Horizontal radius around each part's reference point left out.
  double exclusion_above_m = 0.02;   ///< How far above the reference point the exclusion reaches.
  double cell_m = 0.01;              ///< Cell of the distance grid built from the octree [m].
};

struct TaskConfig {
  double saturation_N = 10.0;      ///< Limit on the total guidance force (Omega 7: 12 N).
  double capture_radius_m = 0.02;  ///< Gripper closing this close to a graspable part grasps it.
  double blend_time_s = 0.2;       ///< A phase switch blends the old and new fields over this time.
  double tool_radius_m = 0.01;     ///< The tool is a sphere of this radius for mesh and occupancy fixtures.
  /// While holding, attracting parts (the goal) pull on the held part's lower end instead of the
  /// tool centre: the held part stood on the table, so its end is the tool's height above the
  /// table at the grasp below the tool (needs the table plane from perception).
  bool goal_attracts_held_end = false;
  ExponentialProfile profile;  ///< Default profile of every class.
  std::map<std::string, ClassConfig> classes;
  OccupancyConfig occupancy;

  /// The default task of the paper: bolts attract while free and repel while another is held;
  /// the fixture attracts while a bolt is held.
  static TaskConfig defaults();
  /// Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;
  /// The class entry; throws std::invalid_argument listing the known classes when absent.
  const ClassConfig& class_config(const std::string& class_name) const;
};

/// Parses the `fixtures:` section of a task file (other top-level sections belong to other modules
/// and are ignored; a file without `fixtures:` gives the defaults). Keys absent from the file keep
/// their defaults; an unknown key, a bad role or a bad value is an error naming `source`, the key
/// and what was expected (std::runtime_error).
TaskConfig parse_task_config(const std::string& yaml_text, const std::string& source);
TaskConfig load_task_config(const std::string& path);

}  // namespace vfix::constraints
