#pragma once
// Fixtures made from parts, and the immutable snapshot the 1 kHz loop evaluates.

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vfix/constraints/mesh_distance_field.hpp"
#include "vfix/constraints/part.hpp"
#include "vfix/constraints/task_config.hpp"

namespace octomap {
class OcTree;
}

namespace vfix::constraints {

/// The task phase, decided in the control loop from the gripper (see TaskPhaseTracker).
struct TaskState {
  enum class Phase : unsigned char { kFree, kHolding };
  Phase phase = Phase::kFree;
  int held_track_id = -1;  ///< Valid in kHolding only: a track id, or kUnseenPart.
  /// kHolding: where the point the goal pulls on is, from the tool centre [m] (base frame); zero:
  /// the tool centre itself (see TaskConfig::goal_attracts_held_end).
  Eigen::Vector3d held_end_from_tool_base = Eigen::Vector3d::Zero();

  /// Holding something vision has no track for: every part takes its holding role.
  static constexpr int kUnseenPart = -2;
  static TaskState free() noexcept { return {}; }
  static TaskState holding(int track_id) noexcept { return {Phase::kHolding, track_id}; }
  static TaskState holding_unseen() noexcept { return {Phase::kHolding, kUnseenPart}; }
  bool operator==(const TaskState& o) const noexcept {
    return phase == o.phase && (phase == Phase::kFree || held_track_id == o.held_track_id);
  }
  bool operator!=(const TaskState& o) const noexcept { return !(*this == o); }
};

/// One part as a fixture: an exponential point at its reference point, or, when it repels and has
/// a mesh, the exponential profile on the signed distance from the tool sphere to the mesh.
struct Fixture {
  int track_id = -1;
  std::string class_name;
  Eigen::Vector3d p_base = Eigen::Vector3d::Zero();  ///< Reference point [m].
  Role role_free = Role::kNone;
  Role role_holding = Role::kNone;
  bool graspable = false;
  ExponentialProfile profile;                         ///< Of the point fixture.
  AttractTo attract_to = AttractTo::kPoint;           ///< ClassConfig::attract_to.
  ExponentialProfile surface_profile;                 ///< Of the mesh fixture: the class profile without core.
  std::shared_ptr<const MeshDistanceField> sdf_part;  ///< Signed distance in the part frame, or null.
  Eigen::Isometry3d T_part_base = Eigen::Isometry3d::Identity();  ///< Valid with sdf_part.

  /// The role in that phase (the held part has none).
  Role role(const TaskState& state) const noexcept;
};

class FixtureSet {
 public:
  std::uint64_t version() const noexcept { return version_; }  ///< Increases with every build.
  double stamp_s() const noexcept { return stamp_s_; }         ///< The PartSet's stamp [s].
  const std::vector<Fixture>& fixtures() const noexcept { return fixtures_; }
  bool has_occupancy() const noexcept { return occupancy_ != nullptr; }
  double saturation_N() const noexcept { return saturation_N_; }
  double tool_radius_m() const noexcept { return tool_radius_m_; }
  /// The table under the parts, n . x + d = 0 with n up (base frame); zero: not known.
  const Eigen::Vector4d& table_plane_base() const noexcept { return table_plane_base_; }

  /// Guidance force [N] in the base frame on a tool centred at p_tool_base [m], in that phase,
  /// saturated at saturation_N(). Finite always; zero when p_tool_base is not finite.
  /// Allocation-free, lock-free, bounded time: safe in the 1 kHz loop.
  Eigen::Vector3d force(const Eigen::Vector3d& p_tool_base, const TaskState& state) const noexcept;

  /// Like force() without saturation; this field is -grad potential().
  Eigen::Vector3d unsaturated_force(const Eigen::Vector3d& p_tool_base, const TaskState& state) const noexcept;
  /// Potential energy [J] of the unsaturated field (0 when p is not finite).
  double potential(const Eigen::Vector3d& p_tool_base, const TaskState& state) const noexcept;

  /// Track id of the graspable part whose reference point is nearest to p within radius, or -1.
  int graspable_part_near(const Eigen::Vector3d& p_base, double radius_m) const noexcept;

 private:
  friend class FixtureSetBuilder;
  template <class Visit>
  void visit_terms(const Eigen::Vector3d& p, const TaskState& state, Visit&& visit) const noexcept;

  std::uint64_t version_ = 0;
  double stamp_s_ = 0.0;
  double saturation_N_ = 10.0;
  double tool_radius_m_ = 0.01;
  Eigen::Vector4d table_plane_base_ = Eigen::Vector4d::Zero();
  std::vector<Fixture> fixtures_;
  std::shared_ptr<const DistanceGrid> occupancy_;  ///< Base frame; parts already cut out.
  ExponentialProfile occupancy_profile_;
};

/// Turns PartSets into FixtureSets (off the real-time thread). Mesh distance grids are built once
/// per mesh object and reused while the same mesh keeps coming back in later PartSets.
class FixtureSetBuilder {
 public:
  explicit FixtureSetBuilder(TaskConfig config);

  /// Throws std::invalid_argument naming the part when a position or pose is not finite, a class
  /// is not in the task, a mesh comes without a pose, a mesh is not closed, or a track id repeats.
  /// `occupancy` (optional) is the scene above the table in the base frame.
  std::shared_ptr<const FixtureSet> build(const PartSet& parts, const octomap::OcTree* occupancy = nullptr);

  const TaskConfig& config() const noexcept { return config_; }
  std::size_t cached_mesh_fields() const noexcept { return grid_cache_.size(); }

 private:
  std::shared_ptr<const MeshDistanceField> mesh_field(const std::shared_ptr<const TriangleMesh>& mesh,
                                                      const ExponentialProfile& profile, const std::string& what);

  TaskConfig config_;
  std::uint64_t next_version_ = 1;
  struct CachedGrid {
    std::weak_ptr<const TriangleMesh> mesh;
    double reach_m;
    std::shared_ptr<const MeshDistanceField> field;
  };
  std::map<const TriangleMesh*, CachedGrid> grid_cache_;
};

}  // namespace vfix::constraints
