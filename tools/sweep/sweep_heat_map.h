// @brief The colour error as a picture: the heat ramp (after matplotlib's inferno) and the map
// of a frame's per-pixel colour error on it, one function for the sweep's point strips and the
// contact sheet's heat maps.
#pragma once

#include <glm/glm.hpp>

#include "frame/renderer.h"

namespace vs::sweep {

// The heat ramp (inferno, 5 stops) at v in [0, 1] (clamped) as linear RGB.
glm::vec3 heatColour(float v);

// Per pixel the largest abs colour difference of frame and reference over R, G, B, A
// (colourErrorMap), coloured on [0, scale] (scale <= 0: every pixel the ramp's bottom), opaque.
// Throws std::invalid_argument on a size mismatch.
Image heatMap(const Image& frame, const Image& reference, double scale);

}  // namespace vs::sweep
