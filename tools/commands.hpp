#pragma once
// Each subcommand registers its options on the app and runs when selected.

#include <CLI/CLI.hpp>
#include <functional>

namespace vfix::tools {

/// Adds `vfix force` to the app; returns the function to run when it is selected.
std::function<int()> add_force_command(CLI::App& app);
std::function<int()> add_eval_stereo_command(CLI::App& app);
std::function<int()> add_calibrate_command(CLI::App& app);
std::function<int()> add_render_dataset_command(CLI::App& app);
std::function<int()> add_detect_command(CLI::App& app);
std::function<int()> add_export_models_command(CLI::App& app);
std::function<int()> add_teleop_command(CLI::App& app);
std::function<int()> add_devices_command(CLI::App& app);
std::function<int()> add_peer_command(CLI::App& app);
std::function<int()> add_perception_node_command(CLI::App& app);

}  // namespace vfix::tools
