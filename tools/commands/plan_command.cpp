#include "commands/plan_command.h"

#include <cstdio>
#include <iostream>

#include "frame/memory_budget.h"
#include "frame/render_plan.h"
#include "frame/renderer.h"
#include "scene/scene.h"

void addPlanCommand(CLI::App& parent, PlanCommand& cmd) {
  cmd.app = parent.add_subcommand(
      "plan", "print the render plan: every stage, runs or left out and why, its memory");
  cmd.app->add_option("scene", cmd.scene, "scene JSON file or builtin:<name>")->required();
  cmd.app->add_option("--set", cmd.sets, "override a scene value: key=value (repeatable)");
  cmd.app->add_option("--backend", cmd.backend, "cpu (the reference) or gpu (GLSL)")
      ->check(CLI::IsMember({"cpu", "gpu"}))
      ->capture_default_str();
  cmd.app->add_option("--mode", cmd.mode, "discrete, exact-shadows or exact (as render --mode)")
      ->check(CLI::IsMember({"discrete", "exact-shadows", "exact"}))
      ->capture_default_str();
  cmd.app->add_flag("--json", cmd.asJson, "print the plan as JSON");
}

namespace {

void printText(const vs::RenderPlan& plan, const std::string& scene) {
  std::printf("plan of %s: backend %s, mode %s, technique %s, %s estimated\n", scene.c_str(),
              vs::backendName(plan.backend), vs::shadowModeName(plan.mode),
              plan.techniqueName.c_str(), vs::formatBytes(plan.memoryBytes()).c_str());
  for (const vs::PlanStage& s : plan.stages)
    std::printf("  %-9s %-26s %12s  %s\n", s.runs ? "runs" : "left out", s.name.c_str(),
                s.runs ? vs::formatBytes(s.memoryBytes).c_str() : "-", s.reason.c_str());
}

}  // namespace

int runPlanCommand(const PlanCommand& cmd) {
  std::vector<vs::Override> overrides;
  for (const auto& s : cmd.sets) overrides.push_back(vs::parseOverride(s));
  const vs::PreparedScene p = vs::prepareScene(vs::loadScene(cmd.scene, overrides));
  const vs::RenderPlan plan =
      vs::makeRenderPlan(p, vs::parseBackend(cmd.backend), vs::parseShadowMode(cmd.mode));
  if (cmd.asJson) {
    nlohmann::json j = plan.toJson();
    j["command"] = "plan";
    j["scene"] = cmd.scene;
    std::cout << j.dump(2) << "\n";
  } else {
    printText(plan, cmd.scene);
  }
  return 0;
}
