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

/// A figure of a few numbers against a swept parameter (e.g. the delay curves).
struct CurveSeries {
  std::string name;
  std::vector<double> x, y;
};
struct CurvePanel {
  std::string title, x_label, y_label;
  std::vector<CurveSeries> series;
};
/// The panels in two columns, each series a line through dots; throws naming the path if it
/// cannot be written.
void write_curve_plot(const std::vector<CurvePanel>& panels, const std::string& path);

}  // namespace vfix::sim
