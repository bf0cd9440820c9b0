// @brief The options the volshadow commands share: the scene argument, --set, --memory-limit,
// --threads and --json. Each is registered here once, so every command that takes it has the
// same name, help text, default, check and message; a command adds the ones it takes in the
// order its --help lists them.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "scene/scene.h"

namespace vs::cli {

inline constexpr const char* kSetsHelp = "override a scene value: key=value (repeatable)";
inline constexpr const char* kThreadsHelp = "worker threads (0: all)";

struct SceneOptions {
  std::string scene;              // a scene JSON file or builtin:<name>
  std::vector<std::string> sets;  // --set key=value, as given
  std::string memoryLimit;        // --memory-limit as given; empty: the default budget
  int threads = 0;                // --threads; 0: all
  bool asJson = false;            // --json

  // The scene argument, required.
  void addScene(CLI::App& app);
  // The scene argument, optional: `fallback` when none is given.
  void addScene(CLI::App& app, const std::string& fallback);
  void addSets(CLI::App& app, const std::string& help = kSetsHelp);
  void addThreads(CLI::App& app, const std::string& help = kThreadsHelp);
  void addJson(CLI::App& app, const std::string& help);
  void addMemoryLimit(CLI::App& app);

  // The --set values parsed; InputError on one that is not key=value.
  std::vector<Override> overrides() const;
  // Sets the budget of the up-front memory check when --memory-limit was given; InputError on a
  // value that is not a size.
  void applyMemoryLimit() const;
};

// The --set values parsed; InputError on one that is not key=value.
std::vector<Override> parseOverrides(const std::vector<std::string>& sets);

}  // namespace vs::cli
