#include "frame/frame_channels.h"

namespace vs {

const std::vector<std::string>& frameChannels() {
#define VS_FRAME_CHANNEL_NAME(id, name) name,
  static const std::vector<std::string> names = {VS_FRAME_CHANNELS(VS_FRAME_CHANNEL_NAME)};
#undef VS_FRAME_CHANNEL_NAME
  return names;
}

const std::vector<std::string>& exactChannels() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = frameChannels();
    n.push_back("exact_error");
    n.push_back("shadow_error");
    return n;
  }();
  return names;
}

}  // namespace vs
