#include "cli/scene_options.h"

#include "base/memory_limit.h"

namespace vs::cli {
namespace {
constexpr int kMaxThreads = 4096;
}

void SceneOptions::addScene(CLI::App& app) {
  app.add_option("scene", scene, "scene JSON file or builtin:<name>")->required();
}

void SceneOptions::addScene(CLI::App& app, const std::string& fallback) {
  scene = fallback;
  app.add_option("scene", scene, "scene")->capture_default_str();
}

void SceneOptions::addSets(CLI::App& app, const std::string& help) {
  app.add_option("--set", sets, help);
}

void SceneOptions::addThreads(CLI::App& app, const std::string& help) {
  app.add_option("--threads", threads, help)->check(CLI::Range(0, kMaxThreads));
}

void SceneOptions::addJson(CLI::App& app, const std::string& help) {
  app.add_flag("--json", asJson, help);
}

void SceneOptions::addMemoryLimit(CLI::App& app) {
  app.add_option("--memory-limit", memoryLimit,
                 "memory budget of the up-front check, e.g. 2G, 512M (default: half the "
                 "physical memory)");
}

std::vector<Override> SceneOptions::overrides() const { return parseOverrides(sets); }

void SceneOptions::applyMemoryLimit() const {
  if (!memoryLimit.empty())
    setMemoryLimitBytes(parseMemorySize(memoryLimit, "<command line>", "--memory-limit"));
}

std::vector<Override> parseOverrides(const std::vector<std::string>& sets) {
  std::vector<Override> out;
  for (const auto& s : sets) out.push_back(parseOverride(s));
  return out;
}

}  // namespace vs::cli
