// vfix: vision-generated virtual fixtures for teleoperation.
#include <exception>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"vfix: vision-generated virtual fixtures for teleoperation"};
  app.require_subcommand(1);
  const std::vector<std::pair<std::string, std::function<int()>>> commands{
      {"force", vfix::tools::add_force_command(app)},
      {"eval-stereo", vfix::tools::add_eval_stereo_command(app)},
      {"calibrate", vfix::tools::add_calibrate_command(app)},
      {"render-dataset", vfix::tools::add_render_dataset_command(app)},
      {"detect", vfix::tools::add_detect_command(app)},
      {"export-models", vfix::tools::add_export_models_command(app)},
      {"teleop", vfix::tools::add_teleop_command(app)},
      {"devices", vfix::tools::add_devices_command(app)},
      {"peer", vfix::tools::add_peer_command(app)},
      {"perception-node", vfix::tools::add_perception_node_command(app)},
  };
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& [name, run] : commands) {
      if (app.got_subcommand(name)) return run();
    }
  } catch (const std::exception& e) {
    std::cerr << "vfix: " << e.what() << '\n';
    return 1;
  }
  return 1;
}
