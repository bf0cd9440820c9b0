// `volshadow fog-vdb`: writes the procedural fog (reference/volume/fog_cloud.h, a sparse cloud in
// a large box) as an OpenVDB file, the VDB scene of the measured leave-out table
// (tools/leave-out-table); prints the file's figures.
#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/scene_options.h"
#include "commands/commands.h"
#include "volume/fog_cloud.h"
#include "volume/volume.h"

namespace vs::cli {
namespace {

constexpr int kMinSide = 8, kMaxSide = 1024;  // a 1024^3 fog densifies to 4 GiB

struct FogArgs {
  SceneOptions options;  // --json alone: the fog is no scene
  std::string out;
  int side = 128;
  uint32_t seed = 1;
};

int runFogVdb(const FogArgs& args) {
  const RawGrid g = makeFogCloud(ivec3(args.side), args.seed);
  writeVdb(args.out, g, "density");
  const auto active =
      size_t(std::count_if(g.values.begin(), g.values.end(), [](float v) { return v != 0.0f; }));
  if (args.options.asJson) {
    nlohmann::json j = {{"file", args.out},
                        {"dims", {args.side, args.side, args.side}},
                        {"seed", args.seed},
                        {"active_voxels", active},
                        {"voxels", g.values.size()}};
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("{}: fog of {}^3 voxels, {} active ({:.2f}%)\n", args.out, args.side, active,
               100.0 * double(active) / double(g.values.size()));
  }
  return 0;
}

}  // namespace

Command addFogVdbCommand(CLI::App& parent) {
  auto args = std::make_shared<FogArgs>();
  CLI::App* app = parent.add_subcommand(
      "fog-vdb", "write the procedural fog (a sparse cloud in a large box) as a .vdb");
  app->add_option("out", args->out, "output .vdb file")->required();
  app->add_option("--side", args->side, "the box's side, voxels")
      ->check(CLI::Range(kMinSide, kMaxSide))
      ->capture_default_str();
  app->add_option("--seed", args->seed, "the puffs' seed")->capture_default_str();
  args->options.addJson(*app, "print the file's figures as JSON");
  return {app, [args] { return runFogVdb(*args); }, {}};
}

}  // namespace vs::cli
