// `volshadow plan`: the render plan of a scene (every stage, runs or left out and why, its
// estimated memory) without rendering: no frame, no shadow data.
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli/scene_options.h"
#include "commands/commands.h"
#include "frame/memory_budget.h"
#include "frame/render_plan.h"
#include "frame/renderer.h"

namespace vs::cli {
namespace {

struct PlanArgs {
  SceneOptions options;
  std::string backend = "cpu";
  std::string mode = "discrete";
};

void printText(const RenderPlan& plan, const std::string& scene) {
  std::printf("plan of %s: backend %s, mode %s, technique %s, %s estimated\n", scene.c_str(),
              backendName(plan.backend), shadowModeName(plan.mode), plan.techniqueName.c_str(),
              formatBytes(plan.memoryBytes()).c_str());
  for (const PlanStage& s : plan.stages)
    std::printf("  %-9s %-26s %12s  %s\n", s.runs ? "runs" : "left out", s.name.c_str(),
                s.runs ? formatBytes(s.memoryBytes).c_str() : "-", s.reason.c_str());
}

int runPlan(const PlanArgs& args) {
  const PreparedScene p = prepareScene(loadScene(args.options.scene, args.options.overrides()));
  const RenderPlan plan = makeRenderPlan(p, parseBackend(args.backend), parseShadowMode(args.mode));
  if (args.options.asJson) {
    nlohmann::json j = plan.toJson();
    j["command"] = "plan";
    j["scene"] = args.options.scene;
    std::cout << j.dump(2) << "\n";
  } else {
    printText(plan, args.options.scene);
  }
  return 0;
}

}  // namespace

Command addPlanCommand(CLI::App& parent) {
  auto args = std::make_shared<PlanArgs>();
  CLI::App* app = parent.add_subcommand(
      "plan", "print the render plan: every stage, runs or left out and why, its memory");
  args->options.addScene(*app);
  args->options.addSets(*app);
  app->add_option("--backend", args->backend, "cpu (the reference) or gpu (GLSL)")
      ->check(CLI::IsMember({"cpu", "gpu"}))
      ->capture_default_str();
  app->add_option("--mode", args->mode, "discrete, exact-shadows or exact (as render --mode)")
      ->check(CLI::IsMember({"discrete", "exact-shadows", "exact"}))
      ->capture_default_str();
  args->options.addJson(*app, "print the plan as JSON");
  return {app, [args] { return runPlan(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
