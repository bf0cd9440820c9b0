// `volshadow scenes`: the built-in scenes, a line each: `builtin:<name>` and what it shows.
#include <iostream>

#include "commands/commands.h"
#include "scene/builtin_scenes.h"

namespace vs::cli {
namespace {

int runScenes() {
  for (const auto& s : builtinScenes())
    std::cout << "builtin:" << s.name << "  " << s.description << "\n";
  return 0;
}

}  // namespace

Command addScenesCommand(CLI::App& parent) {
  return {parent.add_subcommand("scenes", "list the built-in scenes"), runScenes, {}};
}

}  // namespace vs::cli
