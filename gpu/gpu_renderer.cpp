#include "gpu_renderer.h"

#include <chrono>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <optional>

#include "base/clock.h"
#include "base/error.h"
#include "frame/memory_budget.h"
#include "gpu_error.h"
#include "scene/camera.h"

namespace vs::gpu {
namespace {

// Texture units of the samplers (the `binding =` of shaders/*.glsl).
enum Unit : GLuint {
  kUnitScratch = 7,  // texture (re)allocation, so the sampler units keep their bindings
  kUnitVolume = 0,
  kUnitTransfer = 1,
  kUnitSkip = 2,
  kUnitShadowMap = 3,
  kUnitDeepLayers = 4,
  kUnitDeepCount = 5,
  kUnitShadowVolume = 6,
  kUnitMeshTriangles = 8,
  kUnitMeshHit = 9,
  kUnitMeshDepth = 10,
  kUnitPreint = 11,
  kUnitSweptField = 12
};
// Texels a row of the mesh triangle texture (4 a triangle).
constexpr int kMeshTextureWidth = 4096;
constexpr GLuint kFrameBinding = 0, kTraceBinding = 1, kMeshTilesBinding = 2;

glm::vec4 v4(vec3 v, float w = 0.0f) { return glm::vec4(float(v.x), float(v.y), float(v.z), w); }

// FNV-1a over the bytes: tells a re-used allocation with new contents from the uploaded data.
// Words are read by memcpy: the data may sit at any alignment (an ivec3 is 4-byte aligned).
uint64_t hashBytes(const void* data, size_t n) {
  const auto* b = static_cast<const uint8_t*>(data);
  uint64_t h = 1469598103934665603ull;
  for (size_t i = 0; i < n / 8; ++i) {
    uint64_t word;
    std::memcpy(&word, b + 8 * i, sizeof word);
    h = (h ^ word) * 1099511628211ull;
  }
  for (size_t i = n / 8 * 8; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

// The box's raster transform: only coverage depends on it (sample positions come from the
// recomputed pixel ray), so it is built in double from the camera's frame.
glm::mat4 clipFromWorld(const Camera& c, vec3 boxMin, vec3 boxMax) {
  glm::dvec3 eye(c.eyeWorld), f(c.forwardWorld), r(c.rightWorld), u(c.upWorld);
  glm::dvec3 centre = 0.5 * (glm::dvec3(boxMin) + glm::dvec3(boxMax));
  double radius = 0.5 * glm::length(glm::dvec3(boxMax) - glm::dvec3(boxMin));
  double far = glm::length(centre - eye) + 2.0 * radius + 1.0;
  glm::dmat4 view(1.0);  // rows: right, up, -forward
  for (int k = 0; k < 3; ++k) {
    view[k][0] = r[k];
    view[k][1] = u[k];
    view[k][2] = -f[k];
  }
  view[3][0] = -glm::dot(r, eye);
  view[3][1] = -glm::dot(u, eye);
  view[3][2] = glm::dot(f, eye);
  glm::dmat4 proj(0.0);
  if (c.orthographic) {
    // Near plane at the eye plane: the CPU's rays start there (tNear clamped to 0).
    proj[0][0] = 1.0 / double(c.halfWidth);
    proj[1][1] = 1.0 / double(c.halfHeight);
    proj[2][2] = -2.0 / far;
    proj[3][2] = -1.0;
    proj[3][3] = 1.0;
  } else {
    double near = 1e-4 * radius;
    double t = double(c.tanHalfFovY), aspect = double(c.width) / double(c.height);
    proj[0][0] = 1.0 / (t * aspect);
    proj[1][1] = 1.0 / t;
    proj[2][2] = (far + near) / (near - far);
    proj[2][3] = -1.0;
    proj[3][2] = 2.0 * far * near / (near - far);
  }
  return glm::mat4(proj * view);
}

// A mesh pass's targets on `fbo`: an R32F colour texture and a 32-bit float depth texture of
// w x h, allocated and attached (the scratch texture unit is active).
void meshTargets(const GlApi& gl, GLuint fbo, GLuint color, GLuint depth, int w, int h) {
  gl.BindTexture(GL_TEXTURE_2D, color);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R32F, w, h, 0, GL_RED, GL_FLOAT, nullptr);
  gl.BindTexture(GL_TEXTURE_2D, depth);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_DEPTH_COMPONENT32F, w, h, 0, GL_DEPTH_COMPONENT, GL_FLOAT,
                nullptr);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color, 0);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_TEXTURE_2D, depth, 0);
}

void setNearest(const GlApi& gl, GLenum target) {
  gl.TexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexParameteri(target, GL_TEXTURE_BASE_LEVEL, 0);
  gl.TexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
}

void checkFramebuffer(const GlApi& gl, const char* what) {
  GLenum status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
  if (status != GL_FRAMEBUFFER_COMPLETE) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%s: framebuffer incomplete (0x%04x)", what, unsigned(status));
    throw GpuError(buf);
  }
}

}  // namespace

VolumeFormat parseVolumeFormat(const std::string& name) {
  if (name == "r32f") return VolumeFormat::R32F;
  if (name == "r16f") return VolumeFormat::R16F;
  throw InputError("<command line>", "--volume-format",
                   "unknown volume texture format '" + name + "' (r32f, r16f)");
}

GpuRenderer::GpuRenderer(const GpuOptions& options)
    : options_(options), ctx_(createGlContext(options.backend)) {
  const GlApi& gl = ctx_->gl();
  // What every frame uses; the rest is created when a frame's plan first uses it
  // (createPlanObjects, tracePixel).
  gl.GenVertexArrays(1, &vao_);
  gl.GenBuffers(1, &ubo_);
  gl.BindBuffer(GL_UNIFORM_BUFFER, ubo_);
  gl.BufferData(GL_UNIFORM_BUFFER, sizeof(FrameBlock), nullptr, GL_DYNAMIC_DRAW);
  volumeTex_ = makeTexture(GL_TEXTURE_3D);
  transferTex_ = makeTexture(GL_TEXTURE_1D);
  for (GLuint& t : frameTargets_) t = makeTexture(GL_TEXTURE_2D);
  gl.GenFramebuffers(1, &frameFbo_);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.PixelStorei(GL_PACK_ALIGNMENT, 1);
  ctx_->check("creating the GPU renderer");
}

GpuRenderer::~GpuRenderer() {
  ctx_->makeCurrent();
  const GlApi& gl = ctx_->gl();
  programs_.clear();
  GLuint textures[] = {volumeTex_,       transferTex_,     skipTex_,          shadowMapTex_,
                       deepLayersTex_,   deepCountTex_,    shadowVolumeTex_,  frameTargets_[0],
                       frameTargets_[1], frameTargets_[2], meshTrianglesTex_, meshHitTex_,
                       meshDepthTex_,    cameraDepthTex_,  preintTex_,        sweptFieldTex_};
  gl.DeleteTextures(GLsizei(std::size(textures)), textures);
  // Names never created are 0, which glDelete* ignores.
  GLuint fbos[] = {frameFbo_, mapFbo_, meshFbo_};
  gl.DeleteFramebuffers(3, fbos);
  GLuint buffers[] = {ubo_, traceBuffer_, meshTilesBuffer_};
  gl.DeleteBuffers(GLsizei(std::size(buffers)), buffers);
  gl.DeleteVertexArrays(1, &vao_);
}

void GpuRenderer::ensureTexture(GLuint& t, GLenum target) {
  if (t == 0) t = makeTexture(target);
}

void GpuRenderer::ensureFramebuffer(GLuint& f) {
  if (f == 0) ctx_->gl().GenFramebuffers(1, &f);
}

void GpuRenderer::createPlanObjects(const RenderPlan& plan, const PreparedScene& p) {
  ctx_->gl().ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  if (p.skip.valid()) ensureTexture(skipTex_, GL_TEXTURE_3D);
  if (p.preint.valid()) ensureTexture(preintTex_, GL_TEXTURE_2D);
  if (p.meshes) {
    ensureTexture(meshTrianglesTex_, GL_TEXTURE_2D);
    ensureTexture(meshHitTex_, GL_TEXTURE_2D);
    ensureTexture(cameraDepthTex_, GL_TEXTURE_2D);
    ensureFramebuffer(meshFbo_);
  }
  if (plan.meshDepthMap) {
    ensureTexture(meshDepthTex_, GL_TEXTURE_2D);
    if (meshTilesBuffer_ == 0) ctx_->gl().GenBuffers(1, &meshTilesBuffer_);
  }
  if (plan.shadowMap) ensureTexture(shadowMapTex_, GL_TEXTURE_2D);
  if (plan.deepShadowMap) {
    ensureTexture(deepLayersTex_, GL_TEXTURE_2D_ARRAY);
    ensureTexture(deepCountTex_, GL_TEXTURE_2D);
  }
  if (plan.meshDepthMap || plan.shadowMap || plan.deepShadowMap) ensureFramebuffer(mapFbo_);
  if (plan.shadowVolume) ensureTexture(shadowVolumeTex_, GL_TEXTURE_3D);
  if (plan.shadowVolume && plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep)
    ensureTexture(sweptFieldTex_, GL_TEXTURE_3D);
  ctx_->gl().ActiveTexture(GL_TEXTURE0);
}

GlObjectCounts GpuRenderer::countGlObjects(GLuint maxName) const {
  ctx_->makeCurrent();
  const GlApi& gl = ctx_->gl();
  GlObjectCounts n;
  for (GLuint name = 1; name <= maxName; ++name) {
    n.textures += gl.IsTexture(name) ? 1 : 0;
    n.buffers += gl.IsBuffer(name) ? 1 : 0;
    n.programs += gl.IsProgram(name) ? 1 : 0;
    n.framebuffers += gl.IsFramebuffer(name) ? 1 : 0;
  }
  return n;
}

GLuint GpuRenderer::makeTexture(GLenum target) {
  const GlApi& gl = ctx_->gl();
  GLuint t = 0;
  gl.GenTextures(1, &t);
  gl.BindTexture(target, t);
  setNearest(gl, target);
  return t;
}

const GlProgram& GpuRenderer::program(const ProgramVariant& v) {
  std::string name = variantName(v);
  auto it = programs_.find(name);
  if (it == programs_.end())
    it = programs_.emplace(name, std::make_unique<GlProgram>(*ctx_, v)).first;
  return *it->second;
}

void GpuRenderer::compile(const ProgramVariant& v) {
  ctx_->makeCurrent();
  program(v);
}

void GpuRenderer::compileAll() {
  ctx_->makeCurrent();
  for (const ProgramVariant& v : allVariants()) program(v);
}

void GpuRenderer::upload(const PreparedScene& p) {
  const GlApi& gl = ctx_->gl();
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  const Volume& v = p.volume;
  // Step 1: the volume, an R32F (or R16F) 3D texture, when its contents changed.
  uint64_t h = hashBytes(v.intensity.data(), v.intensity.size() * sizeof(float)) ^
               uint64_t(v.dims.x) * 73856093u ^ uint64_t(v.dims.y) * 19349663u ^
               uint64_t(v.dims.z) * 83492791u ^ uint64_t(options_.volumeFormat) ^
               hashBytes(&v.windowLo, sizeof v.windowLo) ^
               hashBytes(&v.windowDims, sizeof v.windowDims);
  if (uploadedVolume_ != v.intensity.data() || h != volumeHash_) {
    // The shaders' fetch takes no window (shaders/common.glsl): a cropped volume goes up whole.
    const std::vector<float> whole = v.cropped() ? uncroppedIntensity(v) : std::vector<float>();
    gl.BindTexture(GL_TEXTURE_3D, volumeTex_);
    gl.TexImage3D(GL_TEXTURE_3D, 0, options_.volumeFormat == VolumeFormat::R16F ? GL_R16F : GL_R32F,
                  v.dims.x, v.dims.y, v.dims.z, 0, GL_RED, GL_FLOAT,
                  v.cropped() ? whole.data() : v.intensity.data());
    uploadedVolume_ = v.intensity.data();
    volumeHash_ = h;
  }
  // Step 2: the transfer table, an RGBA32F 1D texture.
  h = hashBytes(p.table.entries.data(), p.table.entries.size() * sizeof(glm::vec4));
  if (uploadedTable_ != p.table.entries.data() || h != tableHash_) {
    gl.BindTexture(GL_TEXTURE_1D, transferTex_);
    gl.TexImage1D(GL_TEXTURE_1D, 0, GL_RGBA32F, p.table.size(), 0, GL_RGBA, GL_FLOAT,
                  p.table.entries.data());
    uploadedTable_ = p.table.entries.data();
    tableHash_ = h;
  }
  // Step 2b: the pre-integrated table, an RGBA32F 2D texture (none when off: never read).
  const glm::vec4* preint = p.preint.valid() ? p.preint.entries.data() : nullptr;
  const int preintSize = p.preint.valid() ? p.preint.size : 0;
  h = preint ? hashBytes(preint, size_t(preintSize) * size_t(preintSize) * sizeof(glm::vec4)) ^
                   uint64_t(preintSize)
             : 0;
  if (preint && (uploadedPreint_ != preint || h != preintHash_)) {
    gl.BindTexture(GL_TEXTURE_2D, preintTex_);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, preintSize, preintSize, 0, GL_RGBA, GL_FLOAT,
                  preint);
    uploadedPreint_ = preint;
    preintHash_ = h;
  }
  // Step 3: the empty-space grid, an R8UI 3D texture of one texel a block (none when off: the
  // shader reads it only with flags.z).
  const void* skipData = p.skip.valid() ? static_cast<const void*>(p.skip.empty.data()) : nullptr;
  ivec3 blocks = p.skip.valid() ? p.skip.blocks : ivec3(1);
  h = skipData ? hashBytes(skipData, size_t(blocks.x) * blocks.y * blocks.z) ^
                     uint64_t(blocks.x) << 40 ^ uint64_t(blocks.y) << 20 ^ uint64_t(blocks.z)
               : 0;
  if (skipData && (uploadedSkip_ != skipData || h != skipHash_)) {
    gl.BindTexture(GL_TEXTURE_3D, skipTex_);
    gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R8UI, blocks.x, blocks.y, blocks.z, 0, GL_RED_INTEGER,
                  GL_UNSIGNED_BYTE, skipData);
    uploadedSkip_ = skipData;
    skipHash_ = h;
  }
  // Step 4: the meshes' triangles, four RGBA32F texels each (v0, v1, v2, albedo).
  if (p.meshes && p.meshes.get() != uploadedMeshes_) {
    std::vector<glm::vec4> texels;
    if (p.meshes)
      for (const TriangleMesh& m : p.meshes->meshes())
        for (const glm::uvec3& t : m.triangles) {
          texels.emplace_back(m.positionsWorld[t.x], 0.0f);
          texels.emplace_back(m.positionsWorld[t.y], 0.0f);
          texels.emplace_back(m.positionsWorld[t.z], 0.0f);
          texels.emplace_back(m.color, 1.0f);
        }
    meshTriangles_ = int(texels.size() / 4);
    const int rows = std::max(1, int((texels.size() + kMeshTextureWidth - 1) / kMeshTextureWidth));
    texels.resize(size_t(rows) * kMeshTextureWidth, glm::vec4(0));
    gl.BindTexture(GL_TEXTURE_2D, meshTrianglesTex_);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, kMeshTextureWidth, rows, 0, GL_RGBA, GL_FLOAT,
                  texels.data());
    uploadedMeshes_ = p.meshes.get();
  }
  gl.ActiveTexture(GL_TEXTURE0);
  ctx_->check("uploading the volume textures");
}

FrameBlock GpuRenderer::frameBlock(const PreparedScene& p, const RaycastSetup& s,
                                   const ShadowState& st, double azimuthOffsetDeg) const {
  const RenderDesc& rd = p.scene.render;
  const Camera c = namingFile(p.scene.sourceName, [&] {
    return makeCamera(p.scene.camera, p.volume.extentWorld(), rd.width, rd.height,
                      azimuthOffsetDeg);
  });
  FrameBlock b;
  b.boxMinWorld = v4(s.boxMinWorld);
  b.boxMaxWorld = v4(s.boxMaxWorld);
  b.invExtentWorld = v4(s.invExtentWorld);
  b.spacingWorld = v4(s.spacingWorld);
  b.dimsReal = v4(s.dimsReal);
  b.dims = glm::ivec4(s.volume.dims, s.transfer.size);
  b.march = glm::vec4(s.stepWorld, s.stepRatio, s.terminationOpacity, 0.0f);
  b.phong = glm::vec4(s.phong.ambient, s.phong.diffuse, s.phong.specular, s.phong.shininess);
  b.flags = glm::ivec4(s.phong.enabled ? 1 : 0, s.light.directional ? 1 : 0, s.skip ? 1 : 0,
                       int(s.phong.model));
  b.scattering = glm::vec4(s.phong.anisotropy, 0.0f, 0.0f, 0.0f);
  b.classification = glm::ivec4(s.preint.texels ? 1 : 0, 0, 0, 0);
  b.toLightWorld = v4(s.light.toLightWorld);
  b.lightPositionWorld = v4(s.light.positionWorld);
  b.lightRadiance = v4(s.light.radiance);
  b.background = glm::vec4(s.background);
  b.eyeWorld = v4(c.eyeWorld);
  b.forwardWorld = v4(c.forwardWorld);
  b.rightWorld = v4(c.rightWorld);
  b.upWorld = v4(c.upWorld);
  b.cameraParams = glm::vec4(c.tanHalfFovY, c.halfWidth, c.halfHeight, 0.0f);
  b.viewport = glm::ivec4(c.width, c.height, c.orthographic ? 1 : 0, 0);
  b.tracePixel = glm::ivec4(-1);
  // The raster transform's depth range covers the volume box and the meshes.
  vec3 boundsMin = s.boxMinWorld, boundsMax = s.boxMaxWorld;
  if (p.meshes) {
    boundsMin = glm::min(boundsMin, p.meshes->boundsMinWorld());
    boundsMax = glm::max(boundsMax, p.meshes->boundsMaxWorld());
  }
  b.clipFromWorld = clipFromWorld(c, boundsMin, boundsMax);
  if (s.skip) {
    b.skipBlocks = glm::ivec4(s.skip->blocks, s.skip->blockSize);
    b.skipParams = glm::vec4(s.skip->invBlockSize, 0, 0, 0);
  } else {
    b.skipBlocks = glm::ivec4(1, 1, 1, 8);
    b.skipParams = glm::vec4(0.125f, 0, 0, 0);
  }
  const LightSpace& ls = st.lightSpace;
  b.lsCentreWorld = v4(ls.centreWorld);
  b.lsRightWorld = v4(ls.rightWorld);
  b.lsUpWorld = v4(ls.upWorld);
  b.lsForwardWorld = v4(ls.forwardWorld);
  b.lsToLightWorld = v4(ls.toLightWorld);
  b.lsPositionWorld = v4(ls.positionWorld);
  b.lsParams = glm::vec4(ls.radius, ls.tanHalfAngle, ls.distanceWorld, ls.nearWorld);
  b.lsFlags = glm::ivec4(ls.directional ? 1 : 0, 0, 0, 0);
  b.feeler =
      glm::vec4(st.feeler.offsetWorld, st.feeler.stepWorld, st.feeler.stepRatio, st.feeler.tau);
  b.technique = glm::vec4(st.biasWorld, st.deep.epsilon, st.feeler.stopDepthLog2, 0);
  const TechniqueDesc& td = p.scene.technique;
  b.mapRes = glm::ivec4(td.mapResolution, td.mapResolution, st.pcf, st.deep.layers);
  b.deepParams = glm::ivec4(st.deep.maxSegmentSamples, 0, 0, 0);
  ivec3 svRes = td.shadowVolumeResolution ? *td.shadowVolumeResolution : p.volume.dims;
  b.shadowVolumeRes = glm::ivec4(svRes, 0);
  b.meshParams = glm::ivec4(p.meshes ? 1 : 0, meshTriangles_, kMeshTextureWidth,
                            meshTilesAcross(td.mapResolution));
  return b;
}

void GpuRenderer::sweepShadowVolume(const ShadowState& st, const SweepSetup& w, ShaderFault fault) {
  const GlApi& gl = ctx_->gl();
  const ivec3 r = w.res;
  // Step 1: one dispatch per slice, in sweep order, each after the previous one's stores.
  gl.BindTexture(GL_TEXTURE_3D, sweptFieldTex_);
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, r.x, r.y, r.z, 0, GL_RED, GL_FLOAT, nullptr);
  gl.BindImageTexture(0, sweptFieldTex_, 0, GL_TRUE, 0, GL_READ_WRITE, GL_R32F);
  gl.UseProgram(program({ShaderPass::ShadowVolumeSweep, st.technique, false, fault}).id());
  gl.Uniform4f(1, float(w.cellsPerWorld.x), float(w.cellsPerWorld.y), float(w.cellsPerWorld.z),
               float(w.cellWorld));
  gl.Uniform4f(2, float(w.gatherShift), 0.0f, 0.0f, 0.0f);
  const int lateralB = r[(w.axis + 1) % 3], lateralC = r[(w.axis + 2) % 3];
  constexpr int kSweepGroup = 8;  // local_size_x/y of the sweep pass
  for (int k = 0; k < w.sliceCount(); ++k) {
    const int index = w.sliceIndex(k);
    gl.Uniform4i(0, w.axis, index, index + w.towardsLight, 0);
    gl.DispatchCompute(GLuint((lateralB + kSweepGroup - 1) / kSweepGroup),
                       GLuint((lateralC + kSweepGroup - 1) / kSweepGroup), 1);
    gl.MemoryBarrier(GL_SHADER_IMAGE_ACCESS_BARRIER_BIT);
  }
  gl.MemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
  // Step 2: the offset's gather and the meshes' factor into the shadow volume.
  gl.ActiveTexture(GL_TEXTURE0 + kUnitSweptField);
  gl.BindTexture(GL_TEXTURE_3D, sweptFieldTex_);
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  gl.BindTexture(GL_TEXTURE_3D, shadowVolumeTex_);
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, r.x, r.y, r.z, 0, GL_RED, GL_FLOAT, nullptr);
  gl.BindImageTexture(0, shadowVolumeTex_, 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
  gl.UseProgram(program({ShaderPass::ShadowVolumeGather, st.technique, false, fault}).id());
  gl.Uniform4i(0, w.axis, 0, 0, 0);
  gl.Uniform4f(1, float(w.cellsPerWorld.x), float(w.cellsPerWorld.y), float(w.cellsPerWorld.z),
               float(w.cellWorld));
  gl.Uniform4f(2, float(w.gatherShift), 0.0f, 0.0f, 0.0f);
  gl.DispatchCompute(GLuint((r.x + 3) / 4), GLuint((r.y + 3) / 4), GLuint((r.z + 3) / 4));
  gl.MemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
}

void GpuRenderer::meshLightPass(const ShadowState& st, const RenderPlan& plan, int res,
                                const std::string& file) {
  const GlApi& gl = ctx_->gl();
  // Step 1: the reference's tile lists, as they are (the same triangles in the same order).
  const MeshTiles tiles = binMeshTriangles(*st.meshes, st.lightSpace, plan.mapResolution);
  GLint maxBlock = 0;
  gl.GetIntegerv(GL_MAX_SHADER_STORAGE_BLOCK_SIZE, &maxBlock);
  if (tiles.words.size() * sizeof(int32_t) > size_t(maxBlock))
    throw InputError(file, "meshes",
                     "the mesh depth map's tile lists (" +
                         std::to_string(tiles.words.size() * sizeof(int32_t)) +
                         " bytes) are over this GL context's storage block limit of " +
                         std::to_string(maxBlock) + " bytes for the GPU path");
  gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, meshTilesBuffer_);
  gl.BufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(tiles.words.size() * sizeof(int32_t)),
                tiles.words.data(), GL_STATIC_DRAW);
  gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, kMeshTilesBinding, meshTilesBuffer_);
  // Step 2: one fragment per texel centre (a viewport triangle) into an R32F target.
  gl.BindTexture(GL_TEXTURE_2D, meshDepthTex_);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R32F, res, res, 0, GL_RED, GL_FLOAT, nullptr);
  gl.BindFramebuffer(GL_FRAMEBUFFER, mapFbo_);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, meshDepthTex_, 0);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0};
  gl.DrawBuffers(1, buffers);
  checkFramebuffer(gl, "mesh light pass");
  gl.Viewport(0, 0, res, res);
  gl.UseProgram(program({ShaderPass::MeshLight, Technique::None, false, ShaderFault::None}).id());
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, 0, 0);
}

void GpuRenderer::shadowPasses(const ShadowState& st, const RenderPlan& plan,
                               const SweepSetup* sweep, const FrameBlock& b, ShaderFault fault,
                               const std::string& file, GpuFrameStats& stats) {
  const GlApi& gl = ctx_->gl();
  const Technique t = st.technique;
  auto t0 = Clock::now();
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  gl.Disable(GL_CULL_FACE);
  gl.Disable(GL_SCISSOR_TEST);
  const int res = b.mapRes.x;
  lastMeshMap_ = false;
  if (plan.meshDepthMap) {
    meshLightPass(st, plan, res, file);
    stats.shadowBuiltWhat = "mesh depth map";
    lastMeshMap_ = true;
  }
  auto also = [&](const char* what) {
    stats.shadowBuiltWhat += stats.shadowBuiltWhat.empty() ? what : std::string(" + ") + what;
  };
  if (plan.shadowMap) {
    // Light-space pass: one fragment per texel centre into an R32F target.
    gl.BindTexture(GL_TEXTURE_2D, shadowMapTex_);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R32F, res, res, 0, GL_RED, GL_FLOAT, nullptr);
    gl.BindFramebuffer(GL_FRAMEBUFFER, mapFbo_);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, shadowMapTex_, 0);
    const GLenum buffers[] = {GL_COLOR_ATTACHMENT0};
    gl.DrawBuffers(1, buffers);
    checkFramebuffer(gl, "shadow map pass");
    gl.Viewport(0, 0, res, res);
    gl.UseProgram(program({ShaderPass::ShadowMap, t, false, ShaderFault::None}).id());
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
    also("shadow map");
  }
  if (plan.deepShadowMap) {
    // Light-space pass: the polyline into 4 RGBA32F layers (two vertices each) and the count.
    gl.BindTexture(GL_TEXTURE_2D_ARRAY, deepLayersTex_);
    gl.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA32F, res, res, kMaxGpuDeepLayers / 2, 0, GL_RGBA,
                  GL_FLOAT, nullptr);
    gl.BindTexture(GL_TEXTURE_2D, deepCountTex_);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_R32F, res, res, 0, GL_RED, GL_FLOAT, nullptr);
    gl.BindFramebuffer(GL_FRAMEBUFFER, mapFbo_);
    for (int l = 0; l < kMaxGpuDeepLayers / 2; ++l)
      gl.FramebufferTextureLayer(GL_FRAMEBUFFER, GLenum(GL_COLOR_ATTACHMENT0 + l), deepLayersTex_,
                                 0, l);
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT4, GL_TEXTURE_2D, deepCountTex_, 0);
    const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2,
                              GL_COLOR_ATTACHMENT3, GL_COLOR_ATTACHMENT4};
    gl.DrawBuffers(5, buffers);
    checkFramebuffer(gl, "deep shadow map pass");
    gl.Viewport(0, 0, res, res);
    gl.UseProgram(program({ShaderPass::DeepShadowMap, t, false, ShaderFault::None}).id());
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
    for (int l = 0; l < 5; ++l)
      gl.FramebufferTexture2D(GL_FRAMEBUFFER, GLenum(GL_COLOR_ATTACHMENT0 + l), GL_TEXTURE_2D, 0,
                              0);
    also("deep shadow map");
  }
  if (plan.shadowVolume && sweep) {
    sweepShadowVolume(st, *sweep, fault);
    also("shadow volume (sweep)");
  } else if (plan.shadowVolume) {
    // Compute pass: the uncached factor at every cell centre of the shadow volume.
    glm::ivec3 r(b.shadowVolumeRes);
    gl.BindTexture(GL_TEXTURE_3D, shadowVolumeTex_);
    gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, r.x, r.y, r.z, 0, GL_RED, GL_FLOAT, nullptr);
    gl.BindImageTexture(0, shadowVolumeTex_, 0, GL_TRUE, 0, GL_WRITE_ONLY, GL_R32F);
    gl.UseProgram(program({ShaderPass::ShadowVolume, t, false, fault}).id());
    gl.DispatchCompute(GLuint((r.x + 3) / 4), GLuint((r.y + 3) / 4), GLuint((r.z + 3) / 4));
    gl.MemoryBarrier(GL_TEXTURE_FETCH_BARRIER_BIT);
    also("shadow volume");
  }
  gl.ActiveTexture(GL_TEXTURE0);
  lastTechnique_ = t;
  lastMapRes_ = res;
  lastShadowVolumeRes_ = ivec3(b.shadowVolumeRes);
  gl.Finish();
  ctx_->check("shadow passes (" + variantName({ShaderPass::Raycast, t}) + ")");
  stats.shadowMs = msSince(t0);
}

void GpuRenderer::ensureTargets(int width, int height) {
  const GlApi& gl = ctx_->gl();
  if (width == targetWidth_ && height == targetHeight_) return;
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  for (GLuint t : frameTargets_) {
    gl.BindTexture(GL_TEXTURE_2D, t);
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, width, height, 0, GL_RGBA, GL_FLOAT, nullptr);
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, frameFbo_);
  for (int k = 0; k < 3; ++k)
    gl.FramebufferTexture2D(GL_FRAMEBUFFER, GLenum(GL_COLOR_ATTACHMENT0 + k), GL_TEXTURE_2D,
                            frameTargets_[k], 0);
  gl.ActiveTexture(GL_TEXTURE0);
  checkFramebuffer(gl, "raycast pass");
  targetWidth_ = width;
  targetHeight_ = height;
}

void GpuRenderer::ensureMeshCameraTargets(int width, int height) {
  if (width == meshTargetWidth_ && height == meshTargetHeight_) return;
  const GlApi& gl = ctx_->gl();
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  // The meshes' camera pass: the visible triangle per pixel, and its depth buffer.
  meshTargets(gl, meshFbo_, meshHitTex_, cameraDepthTex_, width, height);
  checkFramebuffer(gl, "mesh camera pass");
  // Unit kUnitMeshHit reads the triangle target.
  gl.ActiveTexture(GL_TEXTURE0 + kUnitMeshHit);
  gl.BindTexture(GL_TEXTURE_2D, meshHitTex_);
  gl.ActiveTexture(GL_TEXTURE0);
  meshTargetWidth_ = width;
  meshTargetHeight_ = height;
}

void GpuRenderer::raycastPass(const FrameBlock& b, Technique technique, bool trace,
                              ShaderFault fault) {
  const GlApi& gl = ctx_->gl();
  ensureTargets(b.viewport.x, b.viewport.y);
  const bool meshes = b.meshParams.x != 0;
  if (meshes) ensureMeshCameraTargets(b.viewport.x, b.viewport.y);
  if (meshes) {
    // The meshes first, as renderer.cpp's shadeMesh: the triangle each pixel's ray ends at.
    gl.BindFramebuffer(GL_FRAMEBUFFER, meshFbo_);
    const GLenum meshBuffers[] = {GL_COLOR_ATTACHMENT0};
    gl.DrawBuffers(1, meshBuffers);
    gl.Viewport(0, 0, b.viewport.x, b.viewport.y);
    const float none[4] = {-1.0f, 0, 0, 0}, far[1] = {1.0f};
    gl.ClearBufferfv(GL_COLOR, 0, none);
    gl.ClearBufferfv(GL_DEPTH, 0, far);
    gl.Enable(GL_DEPTH_TEST);
    gl.UseProgram(
        program({ShaderPass::MeshCamera, Technique::None, false, ShaderFault::None}).id());
    gl.DrawArrays(GL_TRIANGLES, 0, 3 * b.meshParams.y);
    gl.Disable(GL_DEPTH_TEST);
  }
  gl.BindFramebuffer(GL_FRAMEBUFFER, frameFbo_);
  const GLenum buffers[] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1, GL_COLOR_ATTACHMENT2};
  gl.DrawBuffers(3, buffers);
  gl.Viewport(0, 0, b.viewport.x, b.viewport.y);
  // Pixels the box does not cover keep what a missed ray gives on the CPU.
  const float miss0[4] = {b.background.x, b.background.y, b.background.z, b.background.w};
  const float miss1[4] = {-1.0f, 0.0f, 0.0f, 1.0f};   // depth, samples, opacity, shadow
  const float miss2[4] = {-1.0f, 0.0f, -1.0f, 0.0f};  // light_distance, layers, mesh_triangle
  if (trace) {
    gl.Enable(GL_SCISSOR_TEST);
    gl.Scissor(b.tracePixel.x, b.viewport.y - 1 - b.tracePixel.y, 1, 1);
  } else {
    gl.Disable(GL_SCISSOR_TEST);
  }
  gl.ClearBufferfv(GL_COLOR, 0, miss0);
  gl.ClearBufferfv(GL_COLOR, 1, miss1);
  gl.ClearBufferfv(GL_COLOR, 2, miss2);
  // With meshes every pixel runs (box.vert.glsl draws one viewport-covering triangle), since a
  // mesh outside the box's footprint is seen too.
  if (meshes) {
    gl.Disable(GL_CULL_FACE);
  } else {
    gl.Enable(GL_CULL_FACE);
    gl.CullFace(GL_FRONT);
  }
  gl.UseProgram(program({ShaderPass::Raycast, technique, trace, fault}).id());
  gl.DrawArrays(GL_TRIANGLES, 0, 36);
  gl.Disable(GL_CULL_FACE);
  gl.Disable(GL_SCISSOR_TEST);
  gl.Finish();
  ctx_->check("raycast pass (" + variantName({ShaderPass::Raycast, technique, trace, fault}) + ")");
}

namespace {

// The technique's parameters as the plan sets them up (no CPU data built), and the GPU's
// limit on deep shadow map layers.
std::shared_ptr<ShadowState> gpuShadowParameters(const PreparedScene& p, const RaycastSetup& s,
                                                 const RenderPlan& plan) {
  std::shared_ptr<ShadowState> st = shadowParameters(p, s, plan);
  const bool deepMap = techniqueInfo(st->technique).map == MapData::DeepShadowMap;
  if (deepMap && st->deep.layers > kMaxGpuDeepLayers)
    throw InputError(p.scene.sourceName, "technique.layers",
                     "the GPU path holds at most " + std::to_string(kMaxGpuDeepLayers) +
                         " deep shadow map layers (4 RGBA32F targets), got " +
                         std::to_string(st->deep.layers));
  // The GPU map pass runs the paper's greedy build only.
  if (deepMap && st->deep.compression != DeepCompression::Greedy)
    throw InputError(p.scene.sourceName, "technique.compression",
                     std::string("the GPU path builds only the greedy deep shadow map, got '") +
                         deepCompressionName(st->deep.compression) +
                         "' (render it with --backend cpu)");
  return st;
}

// The scene's sizes against what this GL context can hold: a size over its limits is bad
// input for the GPU path (named by its key), not a GL error after the upload.
void checkGpuLimits(const PreparedScene& p, const GlApi& gl) {
  GLint max2d = 0, max3d = 0, viewport[2] = {0, 0};
  gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max2d);
  gl.GetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
  gl.GetIntegerv(GL_MAX_VIEWPORT_DIMS, viewport);
  const std::string& file = p.scene.sourceName;
  const auto over = [&](const std::string& key, const std::string& what, int size, int limit) {
    if (size > limit)
      throw InputError(file, key,
                       what + " of " + std::to_string(size) +
                           " is over this GL context's limit of " + std::to_string(limit) +
                           " for the GPU path");
  };
  const ivec3 d = p.volume.dims;
  over("volume", "a volume axis", std::max(d.x, std::max(d.y, d.z)), max3d);
  over("transfer_function.table_size", "a transfer table", p.scene.transfer.tableSize, max2d);
  const int limit2d = std::min(max2d, std::min(viewport[0], viewport[1]));
  over("render.width", "an image width", p.scene.render.width, limit2d);
  over("render.height", "an image height", p.scene.render.height, limit2d);
  const TechniqueDesc& td = p.scene.technique;
  const Technique t = parseTechniqueName(td.name);
  if (usesMap(t) || (p.meshes && techniqueInfo(t).lookup != ShadowLookup::One))
    over("technique.resolution", "a map resolution", td.mapResolution, limit2d);
  if (isCached(t)) {
    const ivec3 r = td.shadowVolumeResolution ? *td.shadowVolumeResolution : d;
    over("technique.shadow_volume_resolution", "a shadow volume axis",
         std::max(r.x, std::max(r.y, r.z)), max3d);
  }
  if (p.meshes) {
    const uint64_t rows = (uint64_t(p.meshes->triangleCount()) * 4 + kMeshTextureWidth - 1) /
                          uint64_t(kMeshTextureWidth);
    if (rows > uint64_t(max2d))
      throw InputError(file, "meshes",
                       std::to_string(p.meshes->triangleCount()) +
                           " triangles are over what the GPU path's triangle texture holds (" +
                           std::to_string(uint64_t(max2d) * kMeshTextureWidth / 4) + ")");
  }
}

}  // namespace

FrameBlock GpuRenderer::beginFrame(const PreparedScene& p, double azimuthOffsetDeg,
                                   ShaderFault fault, bool shadowPassesToo, GpuFrameStats& stats,
                                   Technique& technique) {
  const GlApi& gl = ctx_->gl();
  const RaycastSetup setup = makeRaycastSetup(p);
  stats.plan = makeRenderPlan(p, Backend::Gpu, ShadowMode::Discrete);
  std::shared_ptr<ShadowState> st = gpuShadowParameters(p, setup, stats.plan);
  technique = st->technique;
  checkGpuLimits(p, gl);
  checkMemory(estimateRenderMemory(p.scene, memoryNeedsOf(stats.plan, p)), p.scene.sourceName);
  createPlanObjects(stats.plan, p);
  upload(p);
  FrameBlock block = frameBlock(p, setup, *st, azimuthOffsetDeg);
  // Step 1: uniforms and textures of the frame.
  gl.BindBuffer(GL_UNIFORM_BUFFER, ubo_);
  gl.BufferData(GL_UNIFORM_BUFFER, sizeof(FrameBlock), &block, GL_DYNAMIC_DRAW);
  gl.BindBufferBase(GL_UNIFORM_BUFFER, kFrameBinding, ubo_);
  gl.BindVertexArray(vao_);
  const std::pair<GLuint, std::pair<GLenum, GLuint>> bindings[] = {
      {kUnitVolume, {GL_TEXTURE_3D, volumeTex_}},
      {kUnitTransfer, {GL_TEXTURE_1D, transferTex_}},
      {kUnitSkip, {GL_TEXTURE_3D, skipTex_}},
      {kUnitShadowMap, {GL_TEXTURE_2D, shadowMapTex_}},
      {kUnitDeepLayers, {GL_TEXTURE_2D_ARRAY, deepLayersTex_}},
      {kUnitDeepCount, {GL_TEXTURE_2D, deepCountTex_}},
      {kUnitShadowVolume, {GL_TEXTURE_3D, shadowVolumeTex_}},
      {kUnitMeshTriangles, {GL_TEXTURE_2D, meshTrianglesTex_}},
      {kUnitMeshHit, {GL_TEXTURE_2D, meshHitTex_}},
      {kUnitMeshDepth, {GL_TEXTURE_2D, meshDepthTex_}},
      {kUnitPreint, {GL_TEXTURE_2D, preintTex_}}};
  for (const auto& [unit, tex] : bindings) {
    gl.ActiveTexture(GL_TEXTURE0 + unit);
    gl.BindTexture(tex.first, tex.second);
  }
  gl.ActiveTexture(GL_TEXTURE0);
  // Step 2: the technique's passes.
  std::optional<SweepSetup> sweep;
  if (stats.plan.shadowVolume && stats.plan.shadowVolumeBuild == ShadowVolumeBuild::Sweep)
    sweep = namingFile(p.scene.sourceName, [&] {
      return makeSweepSetup(setup, st->lightSpace, st->feeler,
                            st->technique == Technique::RaysOpaqueCached,
                            stats.plan.shadowVolumeResolution);
    });
  if (shadowPassesToo)
    shadowPasses(*st, stats.plan, sweep ? &*sweep : nullptr, block, fault, p.scene.sourceName,
                 stats);
  return block;
}

void GpuRenderer::renderFrame(const PreparedScene& p, double azimuthOffsetDeg, Image& img,
                              GpuFrameStats& stats, ShaderFault fault) {
  ctx_->makeCurrent();
  const GlApi& gl = ctx_->gl();
  stats = GpuFrameStats{};
  Technique technique;
  FrameBlock block = beginFrame(p, azimuthOffsetDeg, fault, true, stats, technique);
  // Step 3: the raycast.
  auto t0 = Clock::now();
  raycastPass(block, technique, false, fault);
  stats.renderMs = msSince(t0);
  // Step 4: read the targets back into the reference's channels, row 0 at the top.
  auto t1 = Clock::now();
  const int w = block.viewport.x, h = block.viewport.y;
  img.width = w;
  img.height = h;
  img.channels = frameChannels();
  img.pixels.resize(size_t(w) * h * img.channels.size());
  readback_.resize(size_t(w) * h * 4);
  gl.BindFramebuffer(GL_FRAMEBUFFER, frameFbo_);
  for (int k = 0; k < 3; ++k) {
    gl.ReadBuffer(GLenum(GL_COLOR_ATTACHMENT0 + k));
    gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_FLOAT, readback_.data());
    const int channels = k < 2 ? 4 : 3;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const float* src = &readback_[(size_t(h - 1 - y) * w + x) * 4];
        float* dst = &img.at(x, y, 4 * k);
        for (int c = 0; c < channels; ++c) dst[c] = src[c];
      }
  }
  ctx_->check("reading back the frame");
  stats.readbackMs = msSince(t1);
  if (PlanStage* s = stats.plan.stage("gpu_pass:raycast")) s->measuredMs = stats.renderMs;
  // The light-space and compute passes are timed together: the time goes to the last of them.
  for (const char* name : {"gpu_pass:shadow_volume", "gpu_pass:deep_shadow_map",
                           "gpu_pass:shadow_map", "gpu_pass:mesh_light"})
    if (PlanStage* s = stats.plan.stage(name); s && s->runs) {
      s->measuredMs = stats.shadowMs;
      break;
    }
}

GpuShadowData GpuRenderer::lastShadowData() const {
  ctx_->makeCurrent();
  const GlApi& gl = ctx_->gl();
  GpuShadowData d;
  d.technique = lastTechnique_;
  d.mapRes = lastMapRes_;
  d.shadowVolumeRes = lastShadowVolumeRes_;
  const Technique t = lastTechnique_;
  const size_t texels = size_t(lastMapRes_) * size_t(lastMapRes_);
  gl.ActiveTexture(GL_TEXTURE0 + kUnitScratch);
  if (techniqueInfo(t).map == MapData::ShadowMap && shadowMapTex_) {
    d.shadowMap.resize(texels);
    gl.BindTexture(GL_TEXTURE_2D, shadowMapTex_);
    gl.GetTexImage(GL_TEXTURE_2D, 0, GL_RED, GL_FLOAT, d.shadowMap.data());
  }
  if (techniqueInfo(t).map == MapData::DeepShadowMap && deepLayersTex_) {
    d.deepLayers.resize(texels * size_t(kMaxGpuDeepLayers / 2));
    gl.BindTexture(GL_TEXTURE_2D_ARRAY, deepLayersTex_);
    gl.GetTexImage(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA, GL_FLOAT, d.deepLayers.data());
    d.deepCount.resize(texels);
    gl.BindTexture(GL_TEXTURE_2D, deepCountTex_);
    gl.GetTexImage(GL_TEXTURE_2D, 0, GL_RED, GL_FLOAT, d.deepCount.data());
  }
  if (lastMeshMap_) {
    d.meshDepth.resize(texels);
    gl.BindTexture(GL_TEXTURE_2D, meshDepthTex_);
    gl.GetTexImage(GL_TEXTURE_2D, 0, GL_RED, GL_FLOAT, d.meshDepth.data());
  }
  if (isCached(t) && shadowVolumeTex_) {
    ivec3 r = lastShadowVolumeRes_;
    d.shadowVolume.resize(size_t(r.x) * size_t(r.y) * size_t(r.z));
    gl.BindTexture(GL_TEXTURE_3D, shadowVolumeTex_);
    gl.GetTexImage(GL_TEXTURE_3D, 0, GL_RED, GL_FLOAT, d.shadowVolume.data());
  }
  gl.ActiveTexture(GL_TEXTURE0);
  ctx_->check("reading back the shadow data");
  return d;
}

GpuTrace GpuRenderer::tracePixel(const PreparedScene& p, double azimuthOffsetDeg, int px, int py,
                                 ShaderFault fault, bool reuseShadowData) {
  ctx_->makeCurrent();
  const GlApi& gl = ctx_->gl();
  const RenderDesc& rd = p.scene.render;
  if (px < 0 || py < 0 || px >= rd.width || py >= rd.height)
    throw InputError(p.scene.sourceName, "pixel", "outside the image");
  // The frame's passes as renderFrame runs them, then the raycast of one pixel, traced.
  GpuFrameStats stats;
  Technique technique;
  FrameBlock block = beginFrame(p, azimuthOffsetDeg, fault, !reuseShadowData, stats, technique);
  block.tracePixel = glm::ivec4(px, py, 0, 0);
  gl.BindBuffer(GL_UNIFORM_BUFFER, ubo_);
  gl.BufferData(GL_UNIFORM_BUFFER, sizeof(FrameBlock), &block, GL_DYNAMIC_DRAW);
  std::vector<uint8_t> zeros(sizeof(TraceHeader) + sizeof(TraceRecord) * size_t(kMaxTraceRecords));
  if (traceBuffer_ == 0) gl.GenBuffers(1, &traceBuffer_);  // only a localising run traces
  gl.BindBuffer(GL_SHADER_STORAGE_BUFFER, traceBuffer_);
  gl.BufferData(GL_SHADER_STORAGE_BUFFER, GLsizeiptr(zeros.size()), zeros.data(), GL_DYNAMIC_READ);
  gl.BindBufferBase(GL_SHADER_STORAGE_BUFFER, kTraceBinding, traceBuffer_);
  raycastPass(block, technique, true, fault);
  gl.MemoryBarrier(GL_BUFFER_UPDATE_BARRIER_BIT);
  TraceHeader header;
  gl.GetBufferSubData(GL_SHADER_STORAGE_BUFFER, 0, sizeof header, &header);
  GpuTrace trace;
  trace.tEntry = header.ray.x;
  trace.sampleCount = int(header.ray.y);
  trace.hit = header.ray.z > 0.5f;
  trace.end = int(header.end.x);
  trace.endOpacity = header.end.y;
  const int count = std::min(int(header.ray.w), kMaxTraceRecords);
  trace.records.resize(size_t(count));
  if (count > 0)
    gl.GetBufferSubData(GL_SHADER_STORAGE_BUFFER, sizeof(TraceHeader),
                        GLsizeiptr(sizeof(TraceRecord) * size_t(count)), trace.records.data());
  ctx_->check("reading back the pixel trace");
  return trace;
}

}  // namespace vs::gpu
