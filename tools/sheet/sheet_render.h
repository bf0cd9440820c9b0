// @brief What a contact sheet shows: every technique's frame with its ms per frame, the exact
// mode's reference, and each technique's colour error against that reference as a heat map on
// one shared scale (the technique rendered again at the reference's size).
#pragma once

#include <functional>
#include <glm/glm.hpp>
#include <string>
#include <vector>

#include "frame/renderer.h"
#include "scene/scene.h"
#include "sweep_metrics.h"

namespace vs::sheet {

// The exact reference's technique: the semi-transparent exact shadow, the continuous ideal
// every technique approximates (opaque ones included, so their error shows what they miss).
constexpr const char* kReferenceTechnique = "rays";

struct SheetOptions {
  std::string scene;
  std::vector<Override> overrides;
  int size = 128;            // each technique's frame, pixels a side
  int exactSize = 64;        // the exact reference and the heat maps, pixels a side
  double exactError = 1e-3;  // the reference's requested absolute error (render.exact_error)
  int threads = 0;
};

struct TechniqueFigures {
  std::string technique;
  double msPerFrame = 0;      // shadow data built and the frame rendered, at `size`
  sweep::ErrorMetrics error;  // at `exactSize`, against the reference
};

struct SheetResult {
  Image sheet;
  Image reference;
  double referenceMs = 0;
  double heatScale = 0;  // the colour error the heat maps' top colour stands for
  std::vector<TechniqueFigures> techniques;
};

// (steps done, steps in all, what is rendering now).
using SheetProgress = std::function<void(int, int, const std::string&)>;

// Renders every technique twice (at size and exactSize) and the reference once, then composes
// the sheet. Throws InputError for a bad scene or override.
SheetResult renderSheet(const SheetOptions& options, const SheetProgress& progress = {});

// A horizontal bar of the heat ramp (sweep::heatColour, the heat maps' colours), 0 on the left and
// the top of the scale on the right.
Image heatLegend(int width, int height);

}  // namespace vs::sheet
