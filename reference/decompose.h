// @brief The error decomposition of a technique on a scene: the same frame in the three modes,
//   shadow approximation error  = discrete vs exact-shadows (the primary march is the same),
//   primary-march discretisation = exact-shadows vs exact (the shadow factors are the same),
// each with its error bar, the exact images' own a-posteriori estimates. The float error (this
// build against a -DVOLSHADOW_DOUBLE=ON build of the same mode) needs a second build and is not
// computed here.
#pragma once

#include "renderer.h"

namespace vs {

// Colour (R, G, B, A) difference of two frames of the same size.
struct ImageDifference {
  double maxAbs = 0, meanAbs = 0;
};
ImageDifference colourDifference(const Image& a, const Image& b);

struct ErrorComponent {
  ImageDifference difference;
  double errorBar = 0;  // the largest exact_error of the exact images compared
};

struct Decomposition {
  Image discrete, exactShadows, exact;
  ErrorComponent shadowApproximation, primaryMarch;
};

Decomposition decompose(const PreparedScene& prepared, int threads = 0);

}  // namespace vs
