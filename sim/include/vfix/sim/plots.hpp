#pragma once
// PNG plots of a session, like the paper's Fig. 6: the tool's 3-D path among the parts (top and
// side views), the force components over time, the force magnitudes, and the tank levels.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "vfix/sim/scene.hpp"
#include "vfix/teleop/log_ring.hpp"

namespace vfix::sim {

struct PlotInput {
  const std::vector<teleop::LogRecord>* records = nullptr;
  const std::vector<Eigen::Vector3d>* tool_path_base = nullptr;  ///< Ground truth, one per cycle.
  const sim::SimScene* scene = nullptr;
  int target_bolt = -1;
  double tank_min_J = 0;
};

/// Writes DIR/path.png, DIR/forces.png, DIR/force_magnitude.png and DIR/tanks.png.
void write_plots(const PlotInput& input, const std::string& dir);

}  // namespace vfix::sim
