// Fuzz target: a scene file and up to four `--set` overrides, through loadScene as
// `volshadow render` and `info` call it. Input: the scene text, then each override's text
// ("key=value"), separated by kPartSeparator lines. A scene that loads must also print
// (`volshadow info` dumps sceneToJson).
#include <cstdint>

#include "base/error.h"
#include "fuzz_util.h"
#include "scene/scene.h"

namespace {
constexpr size_t kMaxOverrides = 4;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parts = vs::fuzz::splitParts(data, size, 1 + kMaxOverrides);
  vs::fuzz::clearScratch();
  const std::string scene = vs::fuzz::writeScratch("scene.json", parts[0]);
  try {
    std::vector<vs::Override> overrides;
    for (size_t i = 1; i < parts.size(); ++i)
      if (!parts[i].empty()) overrides.push_back(vs::parseOverride(parts[i]));
    const vs::Scene s = vs::loadScene(scene, overrides);
    (void)vs::sceneToJson(s).dump(2);
  } catch (const vs::InputError&) {
    // The expected end of bad input: a message naming the file and field.
  }
  return 0;
}
