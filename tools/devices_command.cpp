// vfix devices --config live.yaml: probes every device of the live session and prints what it finds.
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "vfix/live/live_session.hpp"

namespace vfix::tools {

std::function<int()> add_devices_command(CLI::App& app) {
  auto config = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("devices", "Probe the live session's devices and print what answers");
  cmd->footer(
      "Opens each device of live.yaml on its own (the arm until command mode, the master, the wrist sensor,\n"
      "the gripper through activation, a stereo pair from the cameras), prints one line per device, and\n"
      "closes it at zero force. Exit status: the number of devices that failed.");
  cmd->add_option("--config", *config, "live.yaml")->required()->check(CLI::ExistingFile);
  return [config]() {
    const live::LiveConfig c = live::load_live_config(*config);
    return live::probe_devices(c, std::cout);
  };
}

}  // namespace vfix::tools
