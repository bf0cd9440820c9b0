// The `volshadow fog-vdb` subcommand: writes the procedural fog (reference/volume/fog_cloud.h, a
// sparse cloud in a large box) as an OpenVDB file, the measured leave-out table's VDB scene
// (tools/leave-out-table). Registered by tools/cli/volshadow.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>

struct FogCommand {
  CLI::App* app = nullptr;
  std::string out;
  int side = 128;
  uint32_t seed = 1;
  bool asJson = false;
};

// Adds the subcommand to `parent`; `cmd` receives its arguments and must outlive the parse.
void addFogCommand(CLI::App& parent, FogCommand& cmd);
// Writes the file (atomically); prints its figures; returns 0.
int runFogCommand(const FogCommand& cmd);
