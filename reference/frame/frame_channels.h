// @brief The channels of a rendered frame, one table: their order (the enum), their names in
// images and files (frameChannels) and their count (the memory estimate); the CPU and the GPU
// path write the same.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace vs {

// R, G, B, A premultiplied over the background; the ray's statistics; at the first sample with
// non-zero opacity its shadow factor, light distance and deep-map vertices; the mesh triangle the
// ray ended at (-1: none).
#define VS_FRAME_CHANNELS(X)         \
  X(R, "R")                          \
  X(G, "G")                          \
  X(B, "B")                          \
  X(A, "A")                          \
  X(Depth, "depth")                  \
  X(Samples, "samples")              \
  X(Opacity, "opacity")              \
  X(Shadow, "shadow")                \
  X(LightDistance, "light_distance") \
  X(Layers, "layers")                \
  X(MeshTriangle, "mesh_triangle")

enum class FrameChannel {
#define VS_FRAME_CHANNEL_ENUMERATOR(id, name) id,
  VS_FRAME_CHANNELS(VS_FRAME_CHANNEL_ENUMERATOR)
#undef VS_FRAME_CHANNEL_ENUMERATOR
};

#define VS_FRAME_CHANNEL_PLUS_ONE(id, name) +1
inline constexpr std::size_t kFrameChannelCount = 0 VS_FRAME_CHANNELS(VS_FRAME_CHANNEL_PLUS_ONE);
#undef VS_FRAME_CHANNEL_PLUS_ONE

// The exact modes' two channels after the frame's: the estimated absolute error of each colour
// channel and of A, and that of the shadow channel.
enum class ExactChannel : std::size_t { ExactError = kFrameChannelCount, ShadowError };
inline constexpr std::size_t kExactChannelCount = kFrameChannelCount + 2;

// The frame's channel names, in FrameChannel's order.
const std::vector<std::string>& frameChannels();
// frameChannels() and then `exact_error` and `shadow_error` (ExactChannel).
const std::vector<std::string>& exactChannels();

}  // namespace vs
