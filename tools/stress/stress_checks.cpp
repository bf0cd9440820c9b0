// The per-pixel invariants of a frame, and the bounds the model gives them.
#include <algorithm>
#include <cmath>

#include "stress.h"

namespace vs::stress {
namespace {

// Float output channels: a bound computed in double is met up to a few ulp of the values
// (about 1e-7 relative); colours are at most a few units, so 1e-5 is far above rounding and
// far below any modelling error.
constexpr double kColourSlack = 1e-5;
constexpr double kUnitSlack = 1e-6;  // alpha, opacity, S: products and lerps of [0,1] values

Check countCheck(const std::string& name, size_t count, const std::string& detail) {
  Check c{name, count == 0, double(count), 0.0, detail};
  return c;
}

Check excessCheck(const std::string& name, double worstExcess, double slack,
                  const std::string& detail) {
  return Check{name, worstExcess <= slack, std::max(worstExcess, 0.0), slack, detail};
}

// How far v lies outside [lo, hi] (0 inside, infinite for NaN).
double outside(double v, double lo, double hi) {
  if (std::isnan(v)) return INFINITY;
  return std::max(lo - v, v - hi);
}

}  // namespace

FrameBounds modelBounds(const PreparedScene& p) {
  const Scene& sc = p.scene;
  FrameBounds b;
  glm::dvec3 radiance = sc.light.color * sc.light.intensity;
  for (int c = 0; c < 3; ++c) {
    double albedo = 0;
    for (const auto& e : p.table.entries) albedo = std::max(albedo, double(e[c]));
    b.maxColor[c] = sc.shading.enabled
                        ? albedo * (sc.shading.ambient + sc.shading.diffuse * radiance[c]) +
                              sc.shading.specular * radiance[c]
                        : albedo;
  }
  glm::dvec4 bg = sc.render.background;
  for (int c = 0; c < 3; ++c) b.background[c] = bg[c] * bg.a;
  b.background[3] = bg.a;
  return b;
}

std::vector<Check> checkFrame(const Image& img, const FrameBounds& b) {
  const int iA = img.channelIndex("A"), iDepth = img.channelIndex("depth"),
            iOpacity = img.channelIndex("opacity"), iShadow = img.channelIndex("shadow"),
            iLight = img.channelIndex("light_distance");
  size_t nonFinite = 0, lightMismatch = 0;
  double alphaExcess = 0, colourExcess = 0, shadowExcess = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      for (size_t c = 0; c < img.channels.size(); ++c)
        if (!std::isfinite(img.at(x, y, int(c)))) ++nonFinite;
      const double opacity = img.at(x, y, iOpacity);
      alphaExcess =
          std::max({alphaExcess, outside(img.at(x, y, iA), 0, 1), outside(opacity, 0, 1)});
      const double op = std::clamp(std::isfinite(opacity) ? opacity : 0.0, 0.0, 1.0);
      for (int c = 0; c < 3; ++c) {
        double hi = op * b.maxColor[c] + (1 - op) * b.background[c];
        colourExcess = std::max(colourExcess, outside(img.at(x, y, c), 0, hi) / std::max(1.0, hi));
      }
      shadowExcess = std::max(shadowExcess, outside(img.at(x, y, iShadow), 0, 1));
      const float depth = img.at(x, y, iDepth), light = img.at(x, y, iLight);
      const bool hit = depth >= 0;
      if (!std::isfinite(light) || (hit ? !(light >= 0) : light != -1.0f)) ++lightMismatch;
    }
  return {countCheck("finite", nonFinite, "non-finite channel values"),
          excessCheck("alpha in [0,1]", alphaExcess, kUnitSlack, "A and opacity outside [0,1]"),
          excessCheck("colour bound", colourExcess, kColourSlack,
                      "premultiplied colour over opacity*max + (1-opacity)*background, relative"),
          excessCheck("S in [0,1]", shadowExcess, kUnitSlack, "shadow channel outside [0,1]"),
          countCheck("light_distance", lightMismatch,
                     "pixels whose light_distance is not >= 0 exactly where depth >= 0")};
}

}  // namespace vs::stress
