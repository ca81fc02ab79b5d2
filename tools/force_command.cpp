// vfix force: the steady-state guidance force of a parts file, at a point or as a map.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "commands.hpp"
#include "vfix/constraints/fixture_set.hpp"
#include "vfix/constraints/parts_csv.hpp"
#include "vfix/constraints/task_config.hpp"

namespace vfix::tools {
namespace {

using constraints::FixtureSet;
using constraints::TaskConfig;
using constraints::TaskState;

// A map prints one character per cell: beyond this many a side it is no longer a picture.
constexpr int kMaxMapCells = 401;

struct ForceOptions {
  std::string parts_path;
  std::string task_path;
  std::vector<double> at;
  std::optional<int> holding;  ///< Phase HOLDING(id) when given; FREE otherwise.
  bool map = false;
  double map_half_width_m = 0.08;
  double map_step_m = 0.005;
  double map_z_above_m = 0.005;
};

std::string parameters_in_force() {
  const TaskConfig d = TaskConfig::defaults();
  std::ostringstream os;
  os << "Default parameters (a --task file's `fixtures:` section overrides them; docs/constraints.md documents every "
        "key):\n"
     << "  K (gain_N) = " << d.profile.gain_N << " N, lambda (length_m) = " << d.profile.length_m
     << " m, core radius = " << d.profile.core_radius_m << " m (core spring " << d.profile.core_stiffness_N_per_m()
     << " N/m), range = " << d.profile.range_m << " m\n"
     << "  saturation = " << d.saturation_N << " N, capture radius = " << d.capture_radius_m
     << " m, blend time = " << d.blend_time_s << " s, tool radius = " << d.tool_radius_m << " m\n"
     << "  classes: bolt attracts while free and repels while another part is held (graspable);\n"
     << "           fixture does nothing while free and attracts while a part is held.\n"
     << "Output: `fx fy fz` in newtons, robot base frame (x forward, y left, z up).";
  return os.str();
}

// One character per cell: the direction of the horizontal force seen from above (x up the page,
// y to the left), '.' where it is below 0.05 N.
char direction_glyph(const Eigen::Vector3d& f) {
  const double fx = f.x(), fy = f.y();
  if (std::hypot(fx, fy) < 0.05) return '.';
  const double screen_angle = std::atan2(fx, -fy);  // 0: right (-y), pi/2: up (+x)
  static const char glyphs[8] = {'>', '/', '^', '\\', '<', '/', 'v', '\\'};
  const int sector = static_cast<int>(std::lround(screen_angle / (M_PI / 4.0))) & 7;
  return glyphs[sector];
}

void print_map(const FixtureSet& set, const TaskState& state, const std::string& title, const ForceOptions& o) {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& f : set.fixtures()) centre += f.p_base;
  centre /= static_cast<double>(std::max<std::size_t>(1, set.fixtures().size()));
  centre = (centre / o.map_step_m).array().round().matrix() * o.map_step_m;  // parts on a grid fall on cells
  double z = -1e9;
  for (const auto& f : set.fixtures()) z = std::max(z, f.p_base.z());
  z += o.map_z_above_m;
  const int n = static_cast<int>(std::lround(o.map_half_width_m / o.map_step_m));
  std::cout << title << " (top view at z = " << z << " m: x up the page, y to the left; " << o.map_step_m * 1000
            << " mm cells; letters mark parts: B bolt, F fixture)\n";
  double peak = 0.0;
  for (int r = n; r >= -n; --r) {
    std::string row;
    for (int c = n; c >= -n; --c) {
      const Eigen::Vector3d p(centre.x() + r * o.map_step_m, centre.y() + c * o.map_step_m, z);
      const Eigen::Vector3d f = set.force(p, state);
      peak = std::max(peak, f.norm());
      char glyph = direction_glyph(f);
      for (const auto& fx : set.fixtures()) {
        const double half = 0.5 * o.map_step_m;
        if (fx.p_base.x() - p.x() >= -half && fx.p_base.x() - p.x() < half && fx.p_base.y() - p.y() >= -half &&
            fx.p_base.y() - p.y() < half) {
          glyph = fx.class_name.empty() ? '?' : static_cast<char>(std::toupper(fx.class_name[0]));
        }
      }
      row += glyph;
      row += ' ';
    }
    std::cout << "  " << row << '\n';
  }
  std::cout << "  peak |F| on this map: " << peak << " N\n\n";
}

}  // namespace

std::function<int()> add_force_command(CLI::App& app) {
  auto opt = std::make_shared<ForceOptions>();
  CLI::App* cmd = app.add_subcommand("force", "Print the steady-state guidance force of a parts file");
  cmd->footer(parameters_in_force());
  cmd->add_option("--parts", opt->parts_path,
                  "Parts CSV (stamp,track_id,class,x,y,z; base frame, m); the last stamp is used")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--task", opt->task_path, "Task YAML file (its fixtures: section)")->check(CLI::ExistingFile);
  auto* at = cmd->add_option("--at", opt->at, "Tool centre X,Y,Z in the base frame [m]")->delimiter(',')->expected(3);
  cmd->add_option("--holding", opt->holding, "Track id of the held part (phase HOLDING); default: phase FREE");
  auto* map = cmd->add_flag("--map", opt->map, "Print a top-view force map of both phases instead of one force");
  cmd->add_option("--map-half-width", opt->map_half_width_m, "Map half width [m]")->capture_default_str();
  cmd->add_option("--map-step", opt->map_step_m, "Map cell [m]")->capture_default_str();
  at->excludes(map);
  return [opt, cmd]() {
    if (!opt->map && opt->at.size() != 3)
      throw std::runtime_error("force: give --at X,Y,Z or --map (see vfix force --help)");
    if (opt->holding && *opt->holding < 0) {
      throw std::runtime_error("force: --holding " + std::to_string(*opt->holding) +
                               ": a track id is >= 0 (leave --holding out for phase FREE)");
    }
    if (opt->map) {
      const ForceOptions& o = *opt;
      if (!(std::isfinite(o.map_half_width_m) && o.map_half_width_m > 0 && o.map_half_width_m <= 10))
        throw std::runtime_error("force: --map-half-width must be in (0, 10] m");
      if (!(std::isfinite(o.map_step_m) && o.map_step_m > 0))
        throw std::runtime_error("force: --map-step must be a positive number of metres");
      const double cells = 2 * o.map_half_width_m / o.map_step_m + 1;
      if (cells > kMaxMapCells) {
        throw std::runtime_error("force: --map-half-width " + std::to_string(o.map_half_width_m) + " with --map-step " +
                                 std::to_string(o.map_step_m) + " makes " + std::to_string(std::llround(cells)) +
                                 " cells a side; at most " + std::to_string(kMaxMapCells) +
                                 " (a larger --map-step or a smaller --map-half-width)");
      }
    }
    const TaskConfig task =
        opt->task_path.empty() ? TaskConfig::defaults() : constraints::load_task_config(opt->task_path);
    const constraints::PartSet parts = constraints::read_last_parts(opt->parts_path);
    constraints::FixtureSetBuilder builder(task);
    const auto set = builder.build(parts);

    TaskState state = TaskState::free();
    if (opt->holding) {
      const bool known = std::any_of(set->fixtures().begin(), set->fixtures().end(),
                                     [&](const auto& f) { return f.track_id == *opt->holding; });
      if (!known) {
        throw std::runtime_error("force: --holding " + std::to_string(*opt->holding) +
                                 ": no part with that track id in " + opt->parts_path);
      }
      state = TaskState::holding(*opt->holding);
    }
    if (opt->map) {
      std::cout << "vfix force map: " << set->fixtures().size() << " parts from " << opt->parts_path << " (stamp "
                << parts.stamp_s << " s)\n\n";
      print_map(*set, TaskState::free(), "Phase FREE: bolts attract", *opt);
      const int held = opt->holding ? *opt->holding : [&] {
        for (const auto& f : set->fixtures())
          if (f.graspable) return f.track_id;
        return -1;
      }();
      if (held >= 0) {
        print_map(*set, TaskState::holding(held),
                  "Phase HOLDING(" + std::to_string(held) + "): the other bolts repel, the fixture attracts", *opt);
      }
      return 0;
    }
    const Eigen::Vector3d p(opt->at[0], opt->at[1], opt->at[2]);
    if (!p.allFinite()) throw std::runtime_error("force: --at must be three finite numbers");
    const Eigen::Vector3d f = set->force(p, state);
    std::printf("%.6f %.6f %.6f\n", f.x(), f.y(), f.z());
    return 0;
  };
}

}  // namespace vfix::tools
