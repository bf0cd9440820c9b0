#include "sweep_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace vs::sweep {
namespace {

constexpr int kColourChannels = 4;  // R, G, B, A: the first four of every frame

int requireChannel(const Image& image, const std::string& name) {
  const int c = image.channelIndex(name);
  if (c < 0) throw std::invalid_argument("sweep: an image has no channel '" + name + "'");
  return c;
}

void requireSameSize(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height)
    throw std::invalid_argument("sweep: frame and reference differ in size");
}

}  // namespace

double percentile(std::vector<double>& values, double share) {
  if (values.empty()) return 0;
  const size_t n = values.size();
  size_t rank = size_t(std::ceil(share * double(n)));
  rank = std::clamp<size_t>(rank, 1, n) - 1;
  std::nth_element(values.begin(), values.begin() + std::ptrdiff_t(rank), values.end());
  return values[rank];
}

ErrorMetrics measureError(const Image& frame, const Image& colourReference,
                          const Image& shadowReference) {
  requireSameSize(frame, colourReference);
  requireSameSize(frame, shadowReference);
  ErrorMetrics m;
  const size_t pixels = size_t(frame.width) * size_t(frame.height);
  std::vector<double> abs;
  abs.reserve(pixels * kColourChannels);
  double sum = 0, sumSq = 0;
  const int colourError = colourReference.channelIndex("exact_error");
  for (int y = 0; y < frame.height; ++y)
    for (int x = 0; x < frame.width; ++x) {
      for (int c = 0; c < kColourChannels; ++c) {
        const double d = std::abs(double(frame.at(x, y, c)) - double(colourReference.at(x, y, c)));
        abs.push_back(d);
        sum += d;
        sumSq += d * d;
        m.maxAbs = std::max(m.maxAbs, d);
      }
      if (colourError >= 0) {
        const double e = colourReference.at(x, y, colourError);
        m.referenceColourMax = std::max(m.referenceColourMax, e);
        m.referenceColourMean += e;
      }
    }
  const double values = double(abs.size());
  if (values > 0) {
    m.meanAbs = sum / values;
    m.rmse = std::sqrt(sumSq / values);
    m.referenceColourMean /= double(pixels);
  }
  m.p999 = percentile(abs, kPercentile);

  const int sf = requireChannel(frame, "shadow"), df = requireChannel(frame, "depth");
  const int sr = requireChannel(shadowReference, "shadow"),
            dr = requireChannel(shadowReference, "depth");
  const int shadowError = shadowReference.channelIndex("shadow_error");
  double sSum = 0, sSumSq = 0, eSum = 0;
  for (int y = 0; y < frame.height; ++y)
    for (int x = 0; x < frame.width; ++x) {
      if (frame.at(x, y, df) < 0 || shadowReference.at(x, y, dr) < 0) continue;
      const double d = std::abs(double(frame.at(x, y, sf)) - double(shadowReference.at(x, y, sr)));
      ++m.shadowPixels;
      sSum += d;
      sSumSq += d * d;
      m.shadowMaxAbs = std::max(m.shadowMaxAbs, d);
      if (shadowError >= 0) {
        const double e = shadowReference.at(x, y, shadowError);
        m.referenceShadowMax = std::max(m.referenceShadowMax, e);
        eSum += e;
      }
    }
  if (m.shadowPixels > 0) {
    m.shadowMeanAbs = sSum / double(m.shadowPixels);
    m.shadowRmse = std::sqrt(sSumSq / double(m.shadowPixels));
    m.referenceShadowMean = eSum / double(m.shadowPixels);
  }
  return m;
}

std::vector<float> colourErrorMap(const Image& frame, const Image& reference) {
  requireSameSize(frame, reference);
  std::vector<float> map(size_t(frame.width) * size_t(frame.height), 0.0f);
  for (int y = 0; y < frame.height; ++y)
    for (int x = 0; x < frame.width; ++x) {
      float e = 0;
      for (int c = 0; c < kColourChannels; ++c)
        e = std::max(e, std::abs(frame.at(x, y, c) - reference.at(x, y, c)));
      map[size_t(y) * size_t(frame.width) + size_t(x)] = e;
    }
  return map;
}

}  // namespace vs::sweep
