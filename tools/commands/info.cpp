// `volshadow info`: the resolved scene as JSON, every default filled in and what only the data
// can tell (dims, spacing, window, extent).
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/prepared_scene.h"

namespace vs::cli {
namespace {

int runInfo(const SceneOptions& options) {
  options.applyMemoryLimit();
  Scene s = loadScene(options.scene, options.overrides());
  nlohmann::json j = sceneToJson(s);
  const PreparedScene p = prepareScene(s);
  j["volume"]["resolved"] = {
      {"dims", {p.volume.dims.x, p.volume.dims.y, p.volume.dims.z}},
      {"spacing", {p.volume.spacing.x, p.volume.spacing.y, p.volume.spacing.z}},
      {"window", {p.window.x, p.window.y}},
      {"extent_world",
       {p.volume.extentWorld().x, p.volume.extentWorld().y, p.volume.extentWorld().z}}};
  std::cout << j.dump(2) << "\n";
  return 0;
}

}  // namespace

Command addInfoCommand(CLI::App& parent) {
  auto options = std::make_shared<SceneOptions>();
  CLI::App* app =
      parent.add_subcommand("info", "print the resolved scene, every default filled in");
  options->addScene(*app);
  options->addSets(*app);
  options->addMemoryLimit(*app);
  return {app, [options] { return runInfo(*options); }, [options] { return options->scene; }};
}

}  // namespace vs::cli
