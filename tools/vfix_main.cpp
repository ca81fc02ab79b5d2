// vfix: vision-generated virtual fixtures for teleoperation.
#include <exception>
#include <iostream>

#include "commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"vfix: vision-generated virtual fixtures for teleoperation"};
  app.require_subcommand(1);
  const auto run_force = vfix::tools::add_force_command(app);
  CLI11_PARSE(app, argc, argv);
  try {
    if (app.got_subcommand("force")) return run_force();
  } catch (const std::exception& e) {
    std::cerr << "vfix: " << e.what() << '\n';
    return 1;
  }
  return 1;
}
