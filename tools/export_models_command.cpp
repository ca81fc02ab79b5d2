// vfix export-models: the task's CAD models as mesh files (the ones in data/models/).
#include <cstdio>
#include <filesystem>

#include "commands.hpp"
#include "vfix/constraints/mesh_shapes.hpp"
#include "vfix/sim/scene.hpp"

namespace vfix::tools {

std::function<int()> add_export_models_command(CLI::App& app) {
  auto out = std::make_shared<std::string>();
  CLI::App* cmd =
      app.add_subcommand("export-models", "Write the task's CAD models (M10x40 hex bolt, fixture block) as STL");
  cmd->footer("The same parametric models the simulated world renders (metres, z up, standing on z = 0).");
  cmd->add_option("--out", *out, "Output folder")->required();
  return [out]() {
    std::filesystem::create_directories(*out);
    const sim::SimBolt bolt;  // M10 x 40 as the simulated world's default bolt
    const sim::SimFixture fixture;
    const std::string bolt_path = (std::filesystem::path(*out) / "bolt_m10x40.stl").string();
    const std::string fixture_path = (std::filesystem::path(*out) / "fixture_block.stl").string();
    constraints::save_triangle_mesh(constraints::make_hex_bolt(bolt.shank_radius_m, 0.040 - bolt.head_height_m,
                                                               bolt.head_width_m, bolt.head_height_m),
                                    bolt_path);
    constraints::save_triangle_mesh(
        constraints::make_block_with_hole(fixture.size_x_m, fixture.size_y_m, fixture.size_z_m, fixture.hole_radius_m,
                                          fixture.hole_depth_m),
        fixture_path);
    std::printf("export-models: %s, %s\n", bolt_path.c_str(), fixture_path.c_str());
    return 0;
  };
}

}  // namespace vfix::tools
