#include "analysis/decompose.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vs {
namespace {

constexpr int kColourChannels = 4;  // R, G, B, A lead every frame's channels
// A double rounded to float moves by at most half an ulp: 2^-24 of its magnitude.
constexpr double kFloatStorageRounding = 0x1p-24;

double maxChannel(const Image& img, const char* name) {
  const int c = img.channelIndex(name);
  double m = 0;
  if (c < 0) return m;
  for (size_t i = size_t(c); i < img.pixels.size(); i += img.channels.size())
    m = std::max(m, double(img.pixels[i]));
  return m;
}

Image renderIn(const PreparedScene& p, ShadowMode mode, int threads) {
  RenderOptions opt;
  opt.mode = mode;
  opt.threads = threads;
  RenderStats st;
  return renderFrame(p, opt, st);
}

}  // namespace

ImageDifference colourDifference(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw std::logic_error("colourDifference: images of different sizes");
  ImageDifference d;
  const size_t n = size_t(a.width) * size_t(a.height);
  double sum = 0;
  for (size_t px = 0; px < n; ++px)
    for (int c = 0; c < kColourChannels; ++c) {
      double e = std::abs(double(a.pixels[px * a.channels.size() + size_t(c)]) -
                          double(b.pixels[px * b.channels.size() + size_t(c)]));
      d.maxAbs = std::max(d.maxAbs, e);
      sum += e;
    }
  d.meanAbs = n ? sum / double(n * kColourChannels) : 0.0;
  return d;
}

ErrorComponent floatError(const Image& floatBuild, const Image& doubleBuild) {
  ErrorComponent e;
  e.difference = colourDifference(floatBuild, doubleBuild);
  double largest = 0;
  for (size_t i = 0; i < doubleBuild.pixels.size(); i += doubleBuild.channels.size())
    for (int c = 0; c < kColourChannels; ++c)
      largest = std::max(largest, std::abs(double(doubleBuild.pixels[i + size_t(c)])));
  e.errorBar = largest * kFloatStorageRounding;
  return e;
}

Decomposition decompose(const PreparedScene& p, int threads) {
  Decomposition r;
  r.discrete = renderIn(p, ShadowMode::Discrete, threads);
  r.exactShadows = renderIn(p, ShadowMode::ExactShadows, threads);
  r.exact = renderIn(p, ShadowMode::Exact, threads);
  const double barShadows = maxChannel(r.exactShadows, "exact_error");
  r.shadowApproximation = {colourDifference(r.discrete, r.exactShadows), barShadows};
  r.primaryMarch = {colourDifference(r.exactShadows, r.exact),
                    barShadows + maxChannel(r.exact, "exact_error")};
  return r;
}

}  // namespace vs
