// @brief The error decomposition of a technique on a scene: the same frame in the three modes,
//   shadow approximation error  = discrete vs exact-shadows (the primary march is the same),
//   primary-march discretisation = exact-shadows vs exact (the shadow factors are the same),
// each with its error bar, the exact images' own a-posteriori estimates; and the float error,
// this build's image against the same mode rendered by the reference built in double (the
// command runs that build, volshadow_double, as a subprocess: tools/cli/double_twin.h).
#pragma once

#include "frame/renderer.h"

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

// The float build's rounding error: its image against the double build's of the same frame and
// mode. Error bar: the double image is stored in float, which rounds each value v by at most
// 2^-24 |v| (the largest over the image's colour channels).
ErrorComponent floatError(const Image& floatBuild, const Image& doubleBuild);

}  // namespace vs
