// @brief A float image with named channels, interleaved, row 0 at the top: what every renderer
// fills and every writer takes.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace vs {

struct Image {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<float> pixels;
  float& at(int x, int y, int c) {
    return pixels[(size_t(y) * size_t(width) + size_t(x)) * channels.size() + size_t(c)];
  }
  float at(int x, int y, int c) const {
    return pixels[(size_t(y) * size_t(width) + size_t(x)) * channels.size() + size_t(c)];
  }
  int channelIndex(const std::string& name) const;  // -1 if absent
};

// Throws NonFiniteError naming `who`, the number of non-finite values and the first one's pixel
// and channel, when any value of `image` is NaN or infinite: no NaN is ever written silently.
void requireFinite(const Image& image, const std::string& who);

}  // namespace vs
