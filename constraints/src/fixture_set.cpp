#include "vfix/constraints/fixture_set.hpp"

#include <cmath>
#include <set>
#include <stdexcept>

#include "vfix/constraints/occupancy.hpp"

namespace vfix::constraints {

using Eigen::Vector3d;

Role Fixture::role(const TaskState& state) const noexcept {
  if (state.phase == TaskState::Phase::kFree) return role_free;
  return track_id == state.held_track_id ? Role::kNone : role_holding;
}

// Calls visit(force_term, energy_term) for every active term: the one place that knows how a
// fixture acts, shared by the force and the potential.
template <class Visit>
void FixtureSet::visit_terms(const Vector3d& p, const TaskState& state, Visit&& visit) const noexcept {
  const double table_normal_norm = table_plane_base_.head<3>().norm();
  const bool has_table = table_normal_norm > 1e-9;
  const Vector3d up = has_table ? Vector3d(table_plane_base_.head<3>() / table_normal_norm) : Vector3d::UnitZ();
  for (const Fixture& f : fixtures_) {
    const Role role = f.role(state);
    if (role == Role::kNone) continue;
    if (role == Role::kRepel && f.sdf_part) {
      GridSample s;
      if (!f.sdf_part->sample(f.T_part_base * p, &s)) continue;  // beyond the grid the profile is 0
      const double d = s.distance_m - tool_radius_m_;
      // Deep inside, across a medial axis, no side is nearer: push out along the part's +z.
      const Vector3d dir_part = s.direction.isZero() ? Vector3d::UnitZ() : s.direction;
      visit(f.T_part_base.linear().transpose() * (f.surface_profile.magnitude(d) * dir_part),
            f.surface_profile.energy(d));
      continue;
    }
    // While holding, the goal may pull on the held part's end rather than on the tool centre.
    const bool on_held_end = role == Role::kAttract && state.phase == TaskState::Phase::kHolding;
    Vector3d r = (on_held_end ? Vector3d(p + state.held_end_from_tool_base) : p) - f.p_base;
    if (role == Role::kAttract && f.attract_to == AttractTo::kAxis && has_table) {
      // The distance to the half-line down the axis: below its start only the part across it.
      const double along = r.dot(up);
      if (along < 0) r -= along * up;
    }
    const double d = r.norm();
    if (d >= f.profile.range_m) continue;
    const double sign = role == Role::kAttract ? -1.0 : 1.0;
    const Vector3d term = d > 1e-12 ? Vector3d(sign * f.profile.magnitude(d) / d * r) : Vector3d::Zero();
    visit(term, sign * f.profile.energy(d));
  }
  if (occupancy_) {
    GridSample s;
    if (occupancy_->sample(p, &s)) {
      const double d = s.distance_m - tool_radius_m_;
      if (!s.direction.isZero()) visit(occupancy_profile_.magnitude(d) * s.direction, occupancy_profile_.energy(d));
    }
  }
}

Vector3d FixtureSet::unsaturated_force(const Vector3d& p, const TaskState& state) const noexcept {
  if (!p.allFinite()) return Vector3d::Zero();
  Vector3d total = Vector3d::Zero();
  visit_terms(p, state, [&](const Vector3d& f, double) { total += f; });
  return total.allFinite() ? total : Vector3d::Zero();
}

Vector3d FixtureSet::force(const Vector3d& p, const TaskState& state) const noexcept {
  Vector3d total = unsaturated_force(p, state);
  const double n = total.norm();
  if (n > saturation_N_) total *= saturation_N_ / n;
  return total;
}

double FixtureSet::potential(const Vector3d& p, const TaskState& state) const noexcept {
  if (!p.allFinite()) return 0.0;
  double total = 0.0;
  visit_terms(p, state, [&](const Vector3d&, double e) { total += e; });
  return total;
}

int FixtureSet::graspable_part_near(const Vector3d& p, double radius_m) const noexcept {
  int best = -1;
  double best_d = radius_m;
  for (const Fixture& f : fixtures_) {
    if (!f.graspable) continue;
    const double d = (f.p_base - p).norm();
    if (d <= best_d) {
      best_d = d;
      best = f.track_id;
    }
  }
  return best;
}

FixtureSetBuilder::FixtureSetBuilder(TaskConfig config) : config_(std::move(config)) { config_.validate(); }

std::shared_ptr<const MeshDistanceField> FixtureSetBuilder::mesh_field(const std::shared_ptr<const TriangleMesh>& mesh,
                                                                       const ExponentialProfile& profile,
                                                                       const std::string& what) {
  // The field must reach as far as the tool can feel the mesh; beyond it the profile is 0.
  const double reach = config_.tool_radius_m + profile.range_m;
  for (auto it = grid_cache_.begin(); it != grid_cache_.end();) {
    it = it->second.mesh.expired() ? grid_cache_.erase(it) : std::next(it);
  }
  auto it = grid_cache_.find(mesh.get());
  if (it != grid_cache_.end() && it->second.reach_m == reach) return it->second.field;
  mesh->validate_closed(what);
  auto field = std::make_shared<const MeshDistanceField>(*mesh, reach, config_.tool_radius_m + 0.002);
  grid_cache_[mesh.get()] = CachedGrid{mesh, reach, field};
  return field;
}

std::shared_ptr<const FixtureSet> FixtureSetBuilder::build(const PartSet& parts, const octomap::OcTree* occupancy) {
  auto set = std::make_shared<FixtureSet>();
  set->stamp_s_ = parts.stamp_s;
  set->saturation_N_ = config_.saturation_N;
  set->tool_radius_m_ = config_.tool_radius_m;
  set->table_plane_base_ = parts.table_plane_base.allFinite() ? parts.table_plane_base : Eigen::Vector4d::Zero();
  std::set<int> ids;
  for (const Part& part : parts.parts) {
    const std::string what = "part " + std::to_string(part.track_id) + " (" + part.class_name + ")";
    if (!ids.insert(part.track_id).second) throw std::invalid_argument(what + ": track id repeated in the part set");
    if (!part.p_base.allFinite()) throw std::invalid_argument(what + ": position is not finite");
    const ClassConfig& cls = config_.class_config(part.class_name);
    Fixture f;
    f.track_id = part.track_id;
    f.class_name = part.class_name;
    f.p_base = part.p_base;
    f.role_free = cls.free;
    f.role_holding = cls.holding;
    f.graspable = cls.graspable;
    f.profile = cls.profile;
    f.attract_to = cls.attract_to;
    const bool repels = cls.free == Role::kRepel || cls.holding == Role::kRepel;
    if (part.mesh && repels) {
      if (!part.T_base_part) throw std::invalid_argument(what + ": has a mesh but no pose (T_base_part)");
      if (!part.T_base_part->matrix().allFinite()) throw std::invalid_argument(what + ": pose is not finite");
      f.surface_profile = cls.profile;
      f.surface_profile.core_radius_m = 0.0;  // a surface has no centre to settle on
      f.sdf_part = mesh_field(part.mesh, f.surface_profile, what);
      f.T_part_base = part.T_base_part->inverse(Eigen::Isometry);
    }
    set->fixtures_.push_back(std::move(f));
  }
  if (occupancy != nullptr && config_.occupancy.enabled) {
    std::vector<OccupancyExclusion> exclusions;
    for (const Part& part : parts.parts) {
      const ClassConfig& cls = config_.class_config(part.class_name);
      exclusions.push_back({part.p_base,
                            cls.exclusion_radius_m > 0 ? cls.exclusion_radius_m : config_.occupancy.exclusion_radius_m,
                            config_.occupancy.exclusion_above_m});
    }
    set->occupancy_ = build_occupancy_grid(*occupancy, exclusions, config_.occupancy,
                                           config_.tool_radius_m + config_.occupancy.profile.range_m + 0.005);
    set->occupancy_profile_ = config_.occupancy.profile;
  }
  set->version_ = next_version_++;
  return set;
}

}  // namespace vfix::constraints
