// The render plan: every stage decided in one place, runs or left out with a reason; the CPU
// renderer builds exactly the technique data the plan names; `volshadow plan` prints it and
// `render --json` carries the plan as executed.
#include <nlohmann/json.hpp>

#include "base/error.h"
#include "frame/render_plan.h"
#include "test_util.h"

namespace vs::test {
namespace {

PreparedScene small(const std::string& name, const std::string& technique) {
  return prepareScene(loadScene("builtin:" + name, {{"render.width", "16"},
                                                    {"render.height", "16"},
                                                    {"technique.name", "\"" + technique + "\""}}));
}

bool runs(const RenderPlan& plan, const std::string& stage) {
  const PlanStage* s = plan.stage(stage);
  EXPECT_NE(s, nullptr) << stage;
  return s && s->runs;
}

TEST(RenderPlan, AVolumeOnlySceneLeavesOutTheMeshesAndTheDataItsTechniqueDoesNotKeep) {
  PreparedScene p = small("synthetic", "rays");
  RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_TRUE(runs(plan, "volume"));
  EXPECT_TRUE(runs(plan, "transfer_table"));
  EXPECT_TRUE(runs(plan, "empty_space_grid"));
  EXPECT_FALSE(runs(plan, "meshes"));
  EXPECT_FALSE(runs(plan, "mesh_depth_map"));
  EXPECT_FALSE(runs(plan, "shadow_map"));
  EXPECT_FALSE(runs(plan, "deep_shadow_map"));
  EXPECT_FALSE(runs(plan, "shadow_volume"));
  EXPECT_EQ(plan.stage("meshes")->memoryBytes, 0u);
  EXPECT_FALSE(plan.stage("meshes")->reason.empty());
  // The volume's estimate is its floats as stored (the crop's window).
  const ivec3 d = p.volume.windowDims;
  EXPECT_EQ(plan.stage("volume")->memoryBytes, uint64_t(d.x) * d.y * d.z * 4);
  EXPECT_EQ(plan.stage("gpu_pass:raycast"), nullptr);  // a CPU plan has no GPU passes
}

TEST(RenderPlan, OnlyPhongShadingNeedsAGradientAndThePlanNamesTheModel) {
  for (const char* model : {"phong", "emission-absorption", "single-scattering"}) {
    PreparedScene p = prepareScene(
        loadScene("builtin:synthetic", {{"render.width", "16"},
                                        {"render.height", "16"},
                                        {"shading.model", std::string("\"") + model + "\""}}));
    RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
    EXPECT_EQ(plan.gradient, std::string(model) == "phong") << model;
    EXPECT_EQ(plan.shadingModel, model);
    EXPECT_EQ(plan.toJson()["shading_model"], model);
    const nlohmann::json needs = plan.stage("primary_march")->detail["sample_needs"];
    EXPECT_EQ(needs.dump().find("gradient") != std::string::npos, plan.gradient) << model;
  }
  PreparedScene off = prepareScene(
      loadScene("builtin:synthetic",
                {{"render.width", "16"}, {"render.height", "16"}, {"shading.enabled", "false"}}));
  RenderPlan plan = makeRenderPlan(off, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_FALSE(plan.gradient);
  EXPECT_EQ(plan.shadingModel, "off");
}

TEST(RenderPlan, TheTechniqueDecidesItsDataAndTheModeCanLeaveItAllOut) {
  PreparedScene cached = small("synthetic", "rays-cached");
  RenderPlan plan = makeRenderPlan(cached, Backend::Cpu, ShadowMode::Discrete);
  ASSERT_TRUE(runs(plan, "shadow_volume"));
  const ivec3 d = cached.volume.dims;
  EXPECT_EQ(plan.stage("shadow_volume")->detail["cells"].get<uint64_t>(),
            uint64_t(d.x) * d.y * d.z);
  EXPECT_FALSE(runs(makeRenderPlan(cached, Backend::Cpu, ShadowMode::Exact), "shadow_volume"));
  PreparedScene none = small("synthetic", "none");
  RenderPlan nonePlan = makeRenderPlan(none, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_FALSE(runs(nonePlan, "shadow_volume"));
  EXPECT_NE(nonePlan.stage("shadow_volume")->reason.find("none"), std::string::npos);
  EXPECT_TRUE(
      runs(makeRenderPlan(small("synthetic", "shadow-map"), Backend::Cpu, ShadowMode::Discrete),
           "shadow_map"));
}

TEST(RenderPlan, MixedRunsTheMeshesAndTheirDepthMapAndTheGpuPlanListsItsPasses) {
  PreparedScene p = small("mixed", "deep-shadow-map");
  RenderPlan cpu = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  EXPECT_TRUE(runs(cpu, "meshes"));
  EXPECT_TRUE(runs(cpu, "mesh_depth_map"));
  EXPECT_TRUE(runs(cpu, "deep_shadow_map"));
  RenderPlan gpu = makeRenderPlan(p, Backend::Gpu, ShadowMode::Discrete);
  EXPECT_TRUE(runs(gpu, "gpu_pass:mesh_light"));
  EXPECT_TRUE(runs(gpu, "gpu_pass:deep_shadow_map"));
  EXPECT_FALSE(runs(gpu, "gpu_pass:shadow_volume"));
  EXPECT_TRUE(runs(gpu, "gpu_pass:mesh_camera"));
  EXPECT_TRUE(runs(gpu, "gpu_pass:raycast"));
  EXPECT_THROW(makeRenderPlan(p, Backend::Gpu, ShadowMode::Exact), InputError);
}

TEST(RenderPlan, TheCpuRendererBuildsExactlyWhatThePlanNames) {
  PreparedScene p = small("mixed", "none");
  for (const char* technique : {"none", "rays", "shadow-map", "deep-shadow-map-cached"}) {
    p.scene.technique.name = technique;  // the volume and meshes are the same for all four
    RenderStats st;
    renderPrepared(p, ShadowMode::Discrete, 0, &st);
    const RenderPlan& plan = st.plan;
    // builtWhat names each piece of data the build made; the plan's running stages are those.
    auto built = [&](const char* what) {
      return st.shadowBuiltWhat.find(what) != std::string::npos;
    };
    EXPECT_EQ(built("mesh depth map"), runs(plan, "mesh_depth_map")) << technique;
    EXPECT_EQ(built("shadow map") && !built("deep shadow map"), runs(plan, "shadow_map"))
        << technique;
    EXPECT_EQ(built("deep shadow map"), runs(plan, "deep_shadow_map")) << technique;
    EXPECT_EQ(built("shadow volume"), runs(plan, "shadow_volume")) << technique;
    EXPECT_GE(plan.stage("primary_march")->measuredMs, 0.0);
    EXPECT_EQ(plan.stage("primary_march")->counters["rays"].get<uint64_t>(), st.rays);
  }
}

TEST(RenderPlan, ThePlanCommandPrintsJsonWithoutRendering) {
  CliRun r = runCli("plan builtin:synthetic --json --set render.width=16 --set render.height=16");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["command"], "plan");
  EXPECT_EQ(j["backend"], "cpu");
  ASSERT_TRUE(j["stages"].is_array());
  bool sawMeshes = false;
  for (const auto& s : j["stages"]) {
    EXPECT_TRUE(s.contains("runs") && s.contains("reason") && s.contains("memory_bytes"));
    EXPECT_FALSE(s.contains("measured_ms"));  // nothing was rendered
    if (s["stage"] == "meshes") sawMeshes = !s["runs"].get<bool>();
  }
  EXPECT_TRUE(sawMeshes);
}

TEST(RenderPlan, ThePlanCommandPrintsTheGpuPassesAndRefusesBadInput) {
  CliRun text = runCli("plan builtin:mixed --backend gpu");
  ASSERT_EQ(text.exitCode, 0) << text.output;
  EXPECT_NE(text.output.find("gpu_pass:raycast"), std::string::npos);
  EXPECT_NE(text.output.find("left out"), std::string::npos);
  // Bad input: exit 1 naming the field; a bad flag: usage error 2.
  EXPECT_EQ(runCli("plan builtin:synthetic --set technique.name=\\\"bogus\\\"").exitCode, 1);
  EXPECT_EQ(runCli("plan builtin:synthetic --backend tpu").exitCode, 2);
}

TEST(RenderPlan, RenderJsonCarriesThePlanAsExecuted) {
  const std::string out = outputDir("render_plan") + "/frame.exr";
  CliRun r = runCli("render builtin:synthetic -o " + out +
                    " --json --set render.width=16 --set render.height=16");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  ASSERT_TRUE(j.contains("plan"));
  bool measured = false;
  for (const auto& s : j["plan"]["stages"])
    if (s["stage"] == "primary_march") measured = s.contains("measured_ms");
  EXPECT_TRUE(measured);
}

}  // namespace
}  // namespace vs::test
