// The `volshadow sheet` subcommand: a contact sheet of every technique on one scene beside the
// exact reference, with error heat maps (tools/sheet/). Registered by tools/cli/volshadow.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

struct SheetCommand {
  CLI::App* app = nullptr;
  std::string scene, out;
  std::vector<std::string> sets;
  int size = 128, exactSize = 64, threads = 0;
  double exactError = 1e-3;
  bool asJson = false;
};

// Adds the subcommand to `parent`; `cmd` receives its arguments and must outlive the parse.
void addSheetCommand(CLI::App& parent, SheetCommand& cmd);
// Renders and writes the sheet (atomically: no file unless all of it rendered); returns 0.
int runSheetCommand(const SheetCommand& cmd);
