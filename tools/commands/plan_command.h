// The `volshadow plan` subcommand: prints the render plan of a scene (every stage, runs or
// left out and why, estimated memory) without rendering. Registered by tools/cli/volshadow.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

struct PlanCommand {
  CLI::App* app = nullptr;
  std::string scene;
  std::vector<std::string> sets;
  std::string backend = "cpu";
  std::string mode = "discrete";
  bool asJson = false;
};

// Adds the subcommand to `parent`; `cmd` receives its arguments and must outlive the parse.
void addPlanCommand(CLI::App& parent, PlanCommand& cmd);
// Loads and prepares the scene (no frame, no shadow data), prints the plan; returns 0.
int runPlanCommand(const PlanCommand& cmd);
