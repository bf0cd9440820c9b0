// @brief The `sweep` subcommand's flags, registered on the tool's CLI11 app.
#pragma once

#include <CLI/CLI.hpp>

#include "sweep.h"

namespace vs::sweep {

struct CliFlags {
  Options options;
  RunMode mode;
  bool noPlot = false;
};

CLI::App* addSweepCommand(CLI::App& app, CliFlags& flags);
// Runs the parsed command; returns the exit code (InputError propagates).
int runSweepCommand(CliFlags& flags);

}  // namespace vs::sweep
