#include "sweep_heat_map.h"

#include <algorithm>
#include <cmath>

#include "sweep_metrics.h"

namespace vs::sweep {

glm::vec3 heatColour(float v) {
  // After matplotlib's inferno (5 stops), in display sRGB, linearised because the PNG writer
  // encodes linear values.
  static const glm::vec3 kStops[] = {{0.0f, 0.0f, 0.02f},
                                     {0.34f, 0.06f, 0.43f},
                                     {0.73f, 0.21f, 0.33f},
                                     {0.98f, 0.55f, 0.04f},
                                     {0.99f, 1.0f, 0.64f}};
  constexpr int kLast = 4;
  const float x = std::clamp(v, 0.0f, 1.0f) * kLast;
  const int i = std::min(int(x), kLast - 1);
  const glm::vec3 srgb = glm::mix(kStops[i], kStops[i + 1], x - float(i));
  auto linear = [](float c) {
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
  };
  return {linear(srgb.r), linear(srgb.g), linear(srgb.b)};
}

Image heatMap(const Image& frame, const Image& reference, double scale) {
  const std::vector<float> e = colourErrorMap(frame, reference);
  Image img;
  img.width = frame.width;
  img.height = frame.height;
  img.channels = {"R", "G", "B", "A"};
  img.pixels.resize(e.size() * 4);
  for (size_t i = 0; i < e.size(); ++i) {
    const glm::vec3 c = heatColour(scale > 0 ? float(double(e[i]) / scale) : 0.0f);
    img.pixels[4 * i] = c.r;
    img.pixels[4 * i + 1] = c.g;
    img.pixels[4 * i + 2] = c.b;
    img.pixels[4 * i + 3] = 1.0f;
  }
  return img;
}

}  // namespace vs::sweep
