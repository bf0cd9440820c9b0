// @brief Everything the C++ side and the shaders share: the std140 uniform block of a frame and
// the constants of the reference math. Both are written once, here: the GLSL block declaration
// and the constants' `const` lines are generated from these lists into every program's preamble
// (see shader_sources.cpp), and linking a program checks that the GL-reported block size and
// member offsets equal the C++ ones (gl_program.cpp), naming the member otherwise.
//
// @warning Every member is a vec4, ivec4 or mat4, so std140 adds no padding and the C++ layout
// is the GLSL one; a scalar or vec3 member would break that (the static_asserts catch it).
#pragma once

#include <cstddef>
#include <glm/glm.hpp>
#include <limits>

#include "march/raycaster.h"
#include "mesh/mesh_tiles.h"
#include "techniques/deep_shadow_map.h"
#include "techniques/shadow_map.h"

namespace vs::gpu {

// X(C++ type, GLSL type, member): the block `Frame` (binding 0), per frame.
#define VS_FRAME_BLOCK(X)                                                                     \
  /* The volume and its box (RaycastSetup). */                                                \
  X(glm::vec4, vec4, boxMinWorld)      /* xyz */                                              \
  X(glm::vec4, vec4, boxMaxWorld)      /* xyz */                                              \
  X(glm::vec4, vec4, invExtentWorld)   /* xyz */                                              \
  X(glm::vec4, vec4, spacingWorld)     /* xyz */                                              \
  X(glm::vec4, vec4, dimsReal)         /* xyz: dims as float */                               \
  X(glm::ivec4, ivec4, dims)           /* xyz: volume dims, w: transfer table size */         \
  X(glm::vec4, vec4, march)            /* x: stepWorld, y: stepRatio, z: termination */       \
  X(glm::vec4, vec4, phong)            /* ambient, diffuse, specular, shininess */            \
  X(glm::ivec4, ivec4, flags)          /* x: shading on, y: directional, z: skip, w: model */ \
  X(glm::vec4, vec4, scattering)       /* x: Henyey-Greenstein g (single scattering) */       \
  X(glm::ivec4, ivec4, classification) /* x: pre-integrated classification on */              \
  X(glm::vec4, vec4, toLightWorld)     /* xyz */                                              \
  X(glm::vec4, vec4, lightPositionWorld)                                                      \
  X(glm::vec4, vec4, lightRadiance)                                                           \
  X(glm::vec4, vec4, background) /* premultiplied */                                          \
  /* The camera (Camera::generateRay) and the box's raster transform. */                      \
  X(glm::vec4, vec4, eyeWorld)                                                                \
  X(glm::vec4, vec4, forwardWorld)                                                            \
  X(glm::vec4, vec4, rightWorld)                                                              \
  X(glm::vec4, vec4, upWorld)                                                                 \
  X(glm::vec4, vec4, cameraParams) /* tanHalfFovY, halfWidth, halfHeight */                   \
  X(glm::ivec4, ivec4, viewport)   /* width, height, orthographic, - */                       \
  X(glm::ivec4, ivec4, tracePixel) /* xy: the traced pixel (trace variant) */                 \
  X(glm::mat4, mat4, clipFromWorld)                                                           \
  /* Empty-space skipping (EmptySpaceGrid). */                                                \
  X(glm::ivec4, ivec4, skipBlocks) /* xyz: blocks, w: block size */                           \
  X(glm::vec4, vec4, skipParams)   /* x: invBlockSize */                                      \
  /* Light space (LightSpace). */                                                             \
  X(glm::vec4, vec4, lsCentreWorld)                                                           \
  X(glm::vec4, vec4, lsRightWorld)                                                            \
  X(glm::vec4, vec4, lsUpWorld)                                                               \
  X(glm::vec4, vec4, lsForwardWorld)                                                          \
  X(glm::vec4, vec4, lsToLightWorld)                                                          \
  X(glm::vec4, vec4, lsPositionWorld)                                                         \
  X(glm::vec4, vec4, lsParams)  /* x: radius, y: tanHalfAngle */                              \
  X(glm::ivec4, ivec4, lsFlags) /* x: directional */                                          \
  /* The technique (FeelerSetup, DeepShadowParams, ShadowState). */                           \
  X(glm::vec4, vec4, feeler)            /* offsetWorld, stepWorld, stepRatio, tau */          \
  X(glm::vec4, vec4, technique)         /* x: biasWorld, y: epsilon, z: feeler stop depth */  \
  X(glm::ivec4, ivec4, mapRes)          /* xy: map texels, z: pcf, w: layers */               \
  X(glm::ivec4, ivec4, deepParams)      /* x: maxSegmentSamples */                            \
  X(glm::ivec4, ivec4, shadowVolumeRes) /* xyz */                                             \
  /* Meshes (MeshScene, the mesh depth map). */                                               \
  /* x: meshes present, y: triangles, z: texture width, w: tiles a row of the light lists */  \
  X(glm::ivec4, ivec4, meshParams)

struct FrameBlock {
#define VS_BLOCK_MEMBER(ctype, gltype, name) ctype name{};
  VS_FRAME_BLOCK(VS_BLOCK_MEMBER)
#undef VS_BLOCK_MEMBER
};

// std140: every member starts on a 16-byte boundary and the block is a whole number of vec4s.
#define VS_BLOCK_ALIGNED(ctype, gltype, name)                            \
  static_assert(offsetof(FrameBlock, name) % 16 == 0, "std140: " #name); \
  static_assert(sizeof(ctype) % 16 == 0, "std140: " #name " must be vec4-sized");
VS_FRAME_BLOCK(VS_BLOCK_ALIGNED)
#undef VS_BLOCK_ALIGNED
static_assert(sizeof(FrameBlock) == 38 * 16 + 64, "FrameBlock: 38 vec4-sized members, one mat4");
static_assert(std::is_standard_layout_v<FrameBlock>);

// The constants of the reference the shaders use, with their C++ values: X(GLSL type, name,
// value). Written into the preamble with 9 significant digits, which round-trips a float.
#define VS_SHADER_CONSTANTS(X)                                                        \
  X(float, kSampleCountEpsilon, float(vs::kSampleCountEpsilon))                       \
  X(float, kMinGradientMagnitude, float(vs::kMinGradientMagnitude))                   \
  X(float, kNoHit, vs::kNoHit)                                                        \
  X(float, kTinyDirection, 1e-20f) /* intersectBox: |dir| below: huge 1/dir */        \
  X(float, kHugeReciprocal, 1e20f)                                                    \
  X(float, kFar, float(vs::kFarBlockFace)) /* blockExit, slope windows: "no limit" */ \
  X(int, kMaxDeepLayers, kMaxGpuDeepLayers)                                           \
  X(float, kSeriesBelow, float(vs::kSeriesBelow)) /* common.h: the series' range */   \
  X(float, kLn2, float(vs::kLn2))                                                     \
  X(float, kLog2e, float(vs::kLog2e))                                                 \
  X(float, kInv3, float(vs::kInv3))                                                   \
  X(float, kInv5, float(vs::kInv5))                                                   \
  X(float, kInv6, float(vs::kInv6))                                                   \
  X(float, kInv24, float(vs::kInv24))                                                 \
  X(float, kInv120, float(vs::kInv120))                                               \
  X(float, kInv720, float(vs::kInv720))                                               \
  X(float, kOpaqueDepthLog2, float(vs::kOpaqueDepthLog2))                             \
  X(float, kInvFourPi, float(vs::kInvFourPi))                                         \
  X(int, kModelEmissionAbsorption, int(vs::ShadingModel::EmissionAbsorption))         \
  X(int, kModelSingleScattering, int(vs::ShadingModel::SingleScattering))             \
  X(int, kMeshTileTexels, vs::kMeshTileTexels) /* mesh_tiles.h: a tile's side */      \
  VS_TRANSCENDENTAL_CONSTANTS(X)

// transcendental.h's polynomials and range reductions (the shaders' exp2/log2/pow).
#define VS_TRANSCENDENTAL_CONSTANTS(X)               \
  X(float, kExp2C1, vs::kExp2Coeffs[0])              \
  X(float, kExp2C2, vs::kExp2Coeffs[1])              \
  X(float, kExp2C3, vs::kExp2Coeffs[2])              \
  X(float, kExp2C4, vs::kExp2Coeffs[3])              \
  X(float, kExp2C5, vs::kExp2Coeffs[4])              \
  X(float, kExp2C6, vs::kExp2Coeffs[5])              \
  X(float, kLog2C1, vs::kLog2Coeffs[0])              \
  X(float, kLog2C2, vs::kLog2Coeffs[1])              \
  X(float, kLog2C3, vs::kLog2Coeffs[2])              \
  X(float, kLog2C4, vs::kLog2Coeffs[3])              \
  X(float, kLog2C5, vs::kLog2Coeffs[4])              \
  X(float, kLog2C6, vs::kLog2Coeffs[5])              \
  X(float, kLog2C7, vs::kLog2Coeffs[6])              \
  X(float, kLog2C8, vs::kLog2Coeffs[7])              \
  X(float, kLog2C9, vs::kLog2Coeffs[8])              \
  X(float, kLog2C10, vs::kLog2Coeffs[9])             \
  X(float, kExp2Min, vs::kExp2Min)                   \
  X(float, kExp2Overflow, vs::kExp2Overflow)         \
  X(float, kDenormalScale, vs::kDenormalScale)       \
  X(float, kSqrt2, vs::kSqrt2)                       \
  X(int, kFloatExponentBias, vs::kFloatExponentBias) \
  X(int, kFloatMantissaBits, vs::kFloatMantissaBits) \
  X(int, kFloatMantissaMask, vs::kFloatMantissaMask) \
  X(int, kFloatOneBits, vs::kFloatOneBits)           \
  X(int, kDenormalScaleLog2, vs::kDenormalScaleLog2)

// The deep shadow map's render targets hold two (distance, alpha) layers each, four targets.
constexpr int kMaxGpuDeepLayers = 8;

// Per-pixel trace records of the trace variant (parity localization), std430.
struct TraceHeader {
  glm::vec4 ray;  // tEntry, sample count n, hit (1: the box was hit), records written
  glm::vec4 end;  // index after the last sample (r.i at the end), final opacity
};
struct TraceRecord {
  glm::vec4 sample;  // i, t, field value, opacity-corrected alpha (0 when rgba.a <= 0)
  glm::vec4 rgba;    // transfer function
  glm::vec4 shadow;  // x: shadow factor (-1: not evaluated), y: layers at the first (-1: other)
  glm::vec4 dst;     // accumulated colour after the sample
};
constexpr int kMaxTraceRecords = 8192;

}  // namespace vs::gpu
