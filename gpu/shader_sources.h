// @brief The embedded shaders and the assembly of a program stage from them: a generated
// preamble (version, pass and technique defines, the shared constants and the uniform block of
// shader_interface.h), then the shader files, each after a `#line 1 N` directive. N - 1 indexes
// shaderFiles(), so rewriteShaderLog() turns a compiler's "N:line" back into
// "shaders/<file>.glsl:line".
#pragma once

#include <string>
#include <vector>

#include "frame/shadow_technique.h"

namespace vs::gpu {

struct ShaderFile {
  const char* name;  // file name under shaders/
  const char* text;
};
// Generated at build time from shaders/*.glsl (gpu/embed_shaders.cmake).
const std::vector<ShaderFile>& embeddedShaderFiles();
// The shader files every program is assembled from: the embedded ones, or those of the folder
// given to useShaderDirectory (the mutation harness runs parity on edited copies this way,
// without a rebuild).
const std::vector<ShaderFile>& shaderFiles();
// Reads every embedded file's name from `dir` instead (all must be there); an unreadable file is
// an InputError naming it and the `--shader-dir` flag. Call before the first program is built.
void useShaderDirectory(const std::string& dir);
// Back to the embedded files (a test that planted a shader folder restores them).
void useEmbeddedShaders();

enum class ShaderStage { Vertex, Fragment, Compute };
// The passes of a frame: the meshes' camera and light-space passes, light-space map passes, the
// shadow-volume fill (a feeler per cell, or the light sweep's slice step and offset gather), the
// raycast.
enum class ShaderPass {
  Raycast,
  ShadowMap,
  DeepShadowMap,
  ShadowVolume,
  MeshCamera,
  MeshLight,
  ShadowVolumeSweep,
  ShadowVolumeGather
};

// Deliberately wrong variants, compiled only when a test asks, to show the parity oracle
// catches each kind of error and names its stage.
enum class ShaderFault {
  None,
  NoOpacityCorrection,      // alpha used as is, not corrected for the step
  DeepShadowLayerOffByOne,  // the lookup reads the polyline one vertex late
  PcfShifted,               // the PCF kernel one texel off in x
  FrameBlockSwapped,        // the GLSL block with its first two members swapped (link check)
  PixelLocalError           // 1e-4 added to one pixel's red at its first sample (compositing)
};

struct ProgramVariant {
  ShaderPass pass = ShaderPass::Raycast;
  Technique technique = Technique::None;
  bool trace = false;  // the raycast writes one pixel's per-sample trace into an SSBO
  ShaderFault fault = ShaderFault::None;
};

// The source of one stage of a variant's program.
std::string assembleStage(const ProgramVariant& v, ShaderStage stage);
// The stages a pass has: vertex + fragment, or compute.
std::vector<ShaderStage> passStages(ShaderPass pass);
// The scene name of a technique ("deep-shadow-map").
std::string techniqueName(Technique t);
// A readable name: "raycast.deep-shadow-map.trace", "shadow-map-pass".
std::string variantName(const ProgramVariant& v);
// Every variant a frame of some technique uses (what the compile tests go through).
std::vector<ProgramVariant> allVariants();

// Rewrites "N:line" source references of a GLSL compiler log (Mesa's "N:L(C):", glslang's
// "ERROR: N:L:") into "shaders/<file>.glsl:L"; source 0 is "<preamble>".
std::string rewriteShaderLog(const std::string& log);

}  // namespace vs::gpu
