#include "base/image.h"

#include <cmath>

#include "base/error.h"

namespace vs {

int Image::channelIndex(const std::string& name) const {
  for (size_t i = 0; i < channels.size(); ++i)
    if (channels[i] == name) return int(i);
  return -1;
}

void requireFinite(const Image& image, const std::string& who) {
  size_t bad = 0, first = 0;
  for (size_t k = 0; k < image.pixels.size(); ++k)
    if (!std::isfinite(image.pixels[k]) && bad++ == 0) first = k;
  if (bad == 0) return;
  const size_t channels = image.channels.size(), pixel = first / channels;
  throw NonFiniteError(who + " produced " + std::to_string(bad) +
                       " non-finite values; the first is channel " +
                       image.channels[first % channels] + " of pixel (" +
                       std::to_string(pixel % size_t(image.width)) + ", " +
                       std::to_string(pixel / size_t(image.width)) + "); nothing was written");
}

}  // namespace vs
