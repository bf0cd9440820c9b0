// `volshadow techniques`: the technique table (reference/techniques/technique_table.h), a row per
// technique in the table's order: its name, whether it keeps a shadow volume, the light-space
// map it builds, the exact form its exact modes integrate, the scene keys it takes. The scripts
// read their technique lists from here (`--json`), never from a copy.
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/scene_options.h"
#include "commands/commands.h"
#include "sweep_plan.h"
#include "techniques/technique_table.h"

namespace vs::cli {
namespace {

using nlohmann::json;

const char* mapName(MapData map) {
  switch (map) {
    case MapData::None:
      return "none";
    case MapData::ShadowMap:
      return "shadow-map";
    case MapData::DeepShadowMap:
      return "deep-shadow-map";
  }
  return "none";
}

std::vector<std::string> keysOf(const TechniqueInfo& row) {
  std::vector<std::string> keys;
  std::string_view rest = row.keys;
  while (!rest.empty()) {
    const size_t space = rest.find(' ');
    keys.emplace_back(rest.substr(0, space));
    rest = space == std::string_view::npos ? std::string_view() : rest.substr(space + 1);
  }
  return keys;
}

json rowJson(const TechniqueInfo& row) {
  return {{"name", row.name},
          {"cached", row.cached},
          {"map", mapName(row.map)},
          {"exact", sweep::exactFormName(row.exact)},
          {"keys", keysOf(row)}};
}

void printRow(const TechniqueInfo& row) {
  const std::string keys = row.keys.empty() ? "-" : std::string(row.keys);
  std::printf("%-24s %-7s %-16s %-14s %s\n", std::string(row.name).c_str(),
              row.cached ? "yes" : "no", mapName(row.map), sweep::exactFormName(row.exact),
              keys.c_str());
}

int runTechniques(const SceneOptions& options) {
  if (options.asJson) {
    json rows = json::array();
    for (const TechniqueInfo& row : kTechniques) rows.push_back(rowJson(row));
    std::cout << json({{"command", "techniques"}, {"techniques", rows}}).dump(2) << "\n";
    return 0;
  }
  std::printf("%-24s %-7s %-16s %-14s %s\n", "technique", "cached", "map", "exact", "keys");
  for (const TechniqueInfo& row : kTechniques) printRow(row);
  return 0;
}

}  // namespace

Command addTechniquesCommand(CLI::App& parent) {
  auto options = std::make_shared<SceneOptions>();  // --json alone
  CLI::App* app = parent.add_subcommand(
      "techniques", "list the shadow techniques: cached or not, map data, exact form, keys");
  options->addJson(*app, "print the table as JSON");
  return {app, [options] { return runTechniques(*options); }, {}};
}

}  // namespace vs::cli
