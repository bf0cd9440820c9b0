#include "commands/fog_command.h"

#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "volume/fog_cloud.h"
#include "volume/volume.h"

namespace {
constexpr int kMinSide = 8, kMaxSide = 1024;  // a 1024^3 fog densifies to 4 GiB
}

void addFogCommand(CLI::App& parent, FogCommand& cmd) {
  cmd.app = parent.add_subcommand(
      "fog-vdb", "write the procedural fog (a sparse cloud in a large box) as a .vdb");
  cmd.app->add_option("out", cmd.out, "output .vdb file")->required();
  cmd.app->add_option("--side", cmd.side, "the box's side, voxels")
      ->check(CLI::Range(kMinSide, kMaxSide))
      ->capture_default_str();
  cmd.app->add_option("--seed", cmd.seed, "the puffs' seed")->capture_default_str();
  cmd.app->add_flag("--json", cmd.asJson, "print the file's figures as JSON");
}

int runFogCommand(const FogCommand& cmd) {
  const vs::RawGrid g = vs::makeFogCloud(vs::ivec3(cmd.side), cmd.seed);
  vs::writeVdb(cmd.out, g, "density");
  const auto active =
      size_t(std::count_if(g.values.begin(), g.values.end(), [](float v) { return v != 0.0f; }));
  if (cmd.asJson) {
    nlohmann::json j = {{"file", cmd.out},
                        {"dims", {cmd.side, cmd.side, cmd.side}},
                        {"seed", cmd.seed},
                        {"active_voxels", active},
                        {"voxels", g.values.size()}};
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("{}: fog of {}^3 voxels, {} active ({:.2f}%)\n", cmd.out, cmd.side, active,
               100.0 * double(active) / double(g.values.size()));
  }
  return 0;
}
