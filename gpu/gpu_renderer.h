// @brief The GPU path: the reference's frame, drawn with GLSL. Per frame the technique's
// light-space pass (shadow map, deep shadow map) and shadow-volume compute pass run, then the
// raycast pass draws the volume box's back faces into three RGBA32F targets; they are read back
// into the frame channels renderFrame() writes (frame/frame_channels.h). One GL context per
// GpuRenderer, made current by each call: use a GpuRenderer from the thread that created it.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "frame/renderer.h"
#include "gl_context.h"
#include "gl_program.h"
#include "shader_interface.h"
#include "shader_sources.h"
#include "techniques/shadow_volume_sweep.h"

namespace vs::gpu {

enum class VolumeFormat { R32F, R16F };
VolumeFormat parseVolumeFormat(const std::string& name);  // "r32f" | "r16f"; throws InputError

struct GpuOptions {
  GlBackend backend = GlBackend::OSMesa;
  // R16F halves the volume's memory; the CPU reference samples float, so parity is for R32F.
  VolumeFormat volumeFormat = VolumeFormat::R32F;
};

struct GpuFrameStats {
  double shadowMs = 0;    // light-space and shadow-volume passes
  double renderMs = 0;    // the raycast pass (to glFinish)
  double readbackMs = 0;  // render targets into the Image
  std::string shadowBuiltWhat;
  RenderPlan plan;  // the GPU plan the frame executed, its passes' times recorded
};

// The per-sample trace of one pixel from the trace variant (parity localization).
struct GpuTrace {
  bool hit = false;
  float tEntry = 0;
  int sampleCount = 0;  // n before early termination
  int end = 0;          // the index after the last sample when the march ended
  float endOpacity = 0;
  std::vector<TraceRecord> records;
};

// The shadow data the last frame's passes built, read back (parity compares it with the CPU's).
struct GpuShadowData {
  Technique technique = Technique::None;
  int mapRes = 0;
  std::vector<float> shadowMap;       // [j][i] light distance (ShadowMap)
  std::vector<glm::vec4> deepLayers;  // [layer][j][i]: vertices 2 layer, 2 layer + 1
  std::vector<float> deepCount;       // [j][i]
  ivec3 shadowVolumeRes{0};
  std::vector<float> shadowVolume;  // x fastest
  std::vector<float> meshDepth;     // [j][i] the meshes' light-space depth map (with meshes)
};

// GL objects alive in a renderer's context (GpuRenderer::countGlObjects).
struct GlObjectCounts {
  int textures = 0, buffers = 0, programs = 0, framebuffers = 0;
};

class GpuRenderer {
 public:
  explicit GpuRenderer(const GpuOptions& options = {});
  ~GpuRenderer();
  GpuRenderer(const GpuRenderer&) = delete;
  GpuRenderer& operator=(const GpuRenderer&) = delete;

  std::string description() const { return ctx_->description(); }
  // Renders the frame renderFrameInto() renders with the same scene and azimuth offset (the
  // discrete mode; shadow data is built every frame). `fault` selects a deliberately wrong
  // shader variant (tests of the parity oracle only).
  void renderFrame(const PreparedScene& prepared, double azimuthOffsetDeg, Image& image,
                   GpuFrameStats& stats, ShaderFault fault = ShaderFault::None);
  // The same frame's pixel (px, py), row 0 at the top, sample by sample. With
  // `reuseShadowData` the shadow data of the last renderFrame (same scene, same fault) is used
  // as it is instead of being built again.
  GpuTrace tracePixel(const PreparedScene& prepared, double azimuthOffsetDeg, int px, int py,
                      ShaderFault fault = ShaderFault::None, bool reuseShadowData = false);
  GpuShadowData lastShadowData() const;
  // Compiles and links every program variant (the compile test); throws GpuError on the first
  // that fails.
  void compileAll();
  // Compiles and links one variant (throws GpuError as compileAll does).
  void compile(const ProgramVariant& variant);
  // The textures, buffers, programs and framebuffers alive in this renderer's context, by
  // asking GL of every name 1..maxName (glIsTexture, ...): what the frames so far created.
  GlObjectCounts countGlObjects(GLuint maxName = 4096) const;

 private:
  const GlProgram& program(const ProgramVariant& v);
  void upload(const PreparedScene& prepared);
  // Uploads, fills and binds the frame's uniforms and textures, runs the shadow passes when
  // asked; returns the block and the technique.
  FrameBlock beginFrame(const PreparedScene& prepared, double azimuthOffsetDeg, ShaderFault fault,
                        bool shadowPassesToo, GpuFrameStats& stats, Technique& technique);
  FrameBlock frameBlock(const PreparedScene& prepared, const RaycastSetup& setup,
                        const ShadowState& shadow, double azimuthOffsetDeg) const;
  // `sweep`: the light sweep's frame when the plan's shadow volume is swept, else null.
  void shadowPasses(const ShadowState& shadow, const RenderPlan& plan, const SweepSetup* sweep,
                    const FrameBlock& block, ShaderFault fault, const std::string& file,
                    GpuFrameStats& stats);
  // The meshes' light-space depth map into meshDepthTex_ (a map of res x res texels).
  // `file` names the scene in an error.
  void meshLightPass(const ShadowState& shadow, const RenderPlan& plan, int res,
                     const std::string& file);
  // The light sweep into shadowVolumeTex_ (reference/techniques/shadow_volume_sweep.h's twin).
  void sweepShadowVolume(const ShadowState& shadow, const SweepSetup& sweep, ShaderFault fault);
  void raycastPass(const FrameBlock& block, Technique technique, bool trace, ShaderFault fault);
  GLuint makeTexture(GLenum target);
  void ensureTexture(GLuint& texture, GLenum target);  // creates it unless it exists
  void ensureFramebuffer(GLuint& framebuffer);
  // The textures and framebuffers the plan uses beyond the constructor's (volume, transfer
  // table, frame targets): no mesh textures without meshes, no map or shadow-volume texture
  // the plan leaves out, no pre-integration or empty-space texture unless used.
  void createPlanObjects(const RenderPlan& plan, const PreparedScene& prepared);
  void ensureTargets(int width, int height);
  void ensureMeshCameraTargets(int width, int height);

  GpuOptions options_;
  std::unique_ptr<GlContext> ctx_;
  std::map<std::string, std::unique_ptr<GlProgram>> programs_;
  GLuint vao_ = 0, ubo_ = 0, traceBuffer_ = 0;
  GLuint volumeTex_ = 0, transferTex_ = 0, skipTex_ = 0, shadowMapTex_ = 0, deepLayersTex_ = 0,
         deepCountTex_ = 0, shadowVolumeTex_ = 0, preintTex_ = 0, sweptFieldTex_ = 0;
  GLuint frameFbo_ = 0, mapFbo_ = 0, frameTargets_[3] = {0, 0, 0};
  // Meshes: triangles, the camera pass's triangle per pixel and depth, the light pass's map.
  GLuint meshFbo_ = 0, meshTrianglesTex_ = 0, meshHitTex_ = 0, meshDepthTex_ = 0,
         cameraDepthTex_ = 0;
  GLuint meshTilesBuffer_ = 0;  // the light pass's tile lists (reference/mesh/mesh_tiles.h)
  int meshTriangles_ = 0;
  bool lastMeshMap_ = false;  // the last frame built a mesh depth map
  const void* uploadedMeshes_ = nullptr;
  int targetWidth_ = 0, targetHeight_ = 0, meshTargetWidth_ = 0, meshTargetHeight_ = 0;
  // What the volume textures hold (re-uploaded when the prepared scene's data changes).
  const void* uploadedVolume_ = nullptr;
  const void* uploadedTable_ = nullptr;
  const void* uploadedPreint_ = nullptr;
  const void* uploadedSkip_ = nullptr;
  uint64_t volumeHash_ = 0, tableHash_ = 0, skipHash_ = 0, preintHash_ = 0;
  std::vector<float> readback_;
  Technique lastTechnique_ = Technique::None;
  int lastMapRes_ = 0;
  ivec3 lastShadowVolumeRes_{0};
};

}  // namespace vs::gpu
