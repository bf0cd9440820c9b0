// @brief The orbit of the commands that render several frames (render --frames, the benches):
// frame f of n looks from f/n of a full turn around the volume, the light fixed, as the
// paper's benchmark.
#pragma once

namespace vs::cli {

inline constexpr double kFullTurnDeg = 360.0;

// The camera's azimuth offset of frame `frame` of `frames`, degrees.
inline double orbitAzimuthDeg(int frame, int frames) {
  return kFullTurnDeg * double(frame) / double(frames);
}

}  // namespace vs::cli
