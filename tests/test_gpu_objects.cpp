// The GPU renderer creates only the GL objects its plan uses: counted in the context by asking
// GL of every name (glIsTexture, glIsBuffer, glIsProgram, glIsFramebuffer), for a volume-only
// scene, a scene with meshes and a deep shadow map, and a localising (traced) run.
#include <string>

#include "frame/render_plan.h"
#include "gpu_renderer.h"
#include "test_util.h"

namespace vs::test {
namespace {

RawGrid smallBall() {
  const ivec3 dims(20);
  return makeGrid(dims, [](int x, int y, int z) {
    return glm::length(glm::dvec3(x, y, z) - glm::dvec3(9.5)) < 6.0 ? 0.8f : 0.0f;
  });
}

Scene smallScene(const std::string& technique, bool meshes) {
  Scene s = headOnScene(0.3, 16);
  s.shading.enabled = true;
  s.technique.name = technique;
  if (techniqueTakes(technique, "resolution")) s.technique.mapResolution = 32;
  if (meshes) {
    MeshDesc m;
    m.builtin = "plane";
    m.translate = glm::dvec3(0, -12, 0);
    m.scale = glm::dvec3(30);
    s.meshes.push_back(m);
  }
  return s;
}

size_t listed(const RenderPlan& plan, const char* what) {
  return plan.stage("gpu_objects")->detail[what].size();
}

void expectPlanList(const gpu::GlObjectCounts& n, const RenderPlan& plan, int extraBuffers = 0,
                    int extraPrograms = 0) {
  EXPECT_EQ(size_t(n.textures), listed(plan, "textures"));
  EXPECT_EQ(size_t(n.framebuffers), listed(plan, "framebuffers"));
  EXPECT_EQ(size_t(n.buffers), listed(plan, "buffers") + extraBuffers);
  EXPECT_EQ(size_t(n.programs), listed(plan, "programs") + extraPrograms);
}

// One fresh renderer per scene: what its first frame created.
gpu::GlObjectCounts renderAndCount(gpu::GpuRenderer& gpu, const PreparedScene& p,
                                   RenderPlan& plan) {
  Image img;
  gpu::GpuFrameStats st;
  gpu.renderFrame(p, 0.0, img, st);
  plan = st.plan;
  return gpu.countGlObjects();
}

// Then a localising run (a traced pixel) adds the trace buffer and the trace variant alone.
TEST(GpuObjects, VolumeOnlySceneCreatesNoMeshMapOrTraceObjectsUntilLocalising) {
  const PreparedScene p = prepareScene(smallScene("none", false), smallBall());
  gpu::GpuRenderer gpu;
  RenderPlan plan;
  const gpu::GlObjectCounts n = renderAndCount(gpu, p, plan);
  // Volume, transfer table, empty-space grid and the three frame targets; the frame's uniform
  // block; its framebuffer; the raycast program.
  EXPECT_EQ(n.textures, 6);
  EXPECT_EQ(n.buffers, 1);
  EXPECT_EQ(n.framebuffers, 1);
  EXPECT_EQ(n.programs, 1);
  expectPlanList(n, plan);
  gpu.tracePixel(p, 0.0, 8, 8, gpu::ShaderFault::None, true);
  const gpu::GlObjectCounts traced = gpu.countGlObjects();
  EXPECT_EQ(traced.buffers, n.buffers + 1);
  EXPECT_EQ(traced.programs, n.programs + 1);
  EXPECT_EQ(traced.textures, n.textures);
  expectPlanList(traced, plan, 1, 1);
}

TEST(GpuObjects, MeshesAndDeepShadowMapAddTheirTexturesPassesAndNothingElse) {
  gpu::GpuRenderer gpu;
  RenderPlan plan;
  const gpu::GlObjectCounts n =
      renderAndCount(gpu, prepareScene(smallScene("deep-shadow-map", true), smallBall()), plan);
  // The six above, the meshes' triangles, hit and camera depth, the light pass's depth map
  // (no depth buffer: the pass tests triangles itself), the deep map's layers and count.
  EXPECT_EQ(n.textures, 6 + 3 + 1 + 2);
  EXPECT_EQ(n.framebuffers, 3);  // frame, mesh camera, light map
  EXPECT_EQ(n.programs, 4);      // raycast, mesh camera, mesh light, deep shadow map
  EXPECT_EQ(n.buffers, 2);       // the frame's uniforms, the light pass's tile lists
  expectPlanList(n, plan);
}

// A cached technique adds its shadow volume and compute pass; with shading off the plan leaves
// them out, and its list says so.
TEST(GpuObjects, ShadowVolumeOnlyWhenThePlanKeepsIt) {
  Scene s = smallScene("rays-cached", false);
  s.technique.shadowVolumeResolution = ivec3(8);
  gpu::GpuRenderer gpu;
  RenderPlan plan;
  const gpu::GlObjectCounts n = renderAndCount(gpu, prepareScene(s, smallBall()), plan);
  EXPECT_EQ(n.textures, 7);
  EXPECT_EQ(n.programs, 2);
  expectPlanList(n, plan);
  s.shading.enabled = false;
  const RenderPlan unlit =
      makeRenderPlan(prepareScene(s, smallBall()), Backend::Gpu, ShadowMode::Discrete);
  EXPECT_EQ(listed(unlit, "textures"), 6u);
  EXPECT_EQ(listed(unlit, "programs"), 1u);
}

}  // namespace
}  // namespace vs::test
