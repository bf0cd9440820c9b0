// Fuzz target: the `name_WxHxD_type.raw` file-name parser and the raw reader behind it
// (readRawAuto through loadRawGrid). Input: the file stem ('/' and NUL become '_'), then the
// file's bytes, separated by a kPartSeparator line.
#include <algorithm>
#include <cstdint>

#include "base/error.h"
#include "fuzz_util.h"
#include "fuzz_volume_check.h"
#include "volume/volume.h"

namespace {
// Leaves room for ".raw" within a file name's 255 bytes.
constexpr size_t kMaxStemBytes = 200;
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto parts = vs::fuzz::splitParts(data, size, 2);
  std::string stem = parts[0].substr(0, kMaxStemBytes);
  std::replace(stem.begin(), stem.end(), '/', '_');
  std::replace(stem.begin(), stem.end(), '\0', '_');
  vs::fuzz::clearScratch();
  vs::VolumeSource src;
  src.file = vs::fuzz::writeScratch(stem + ".raw", parts[1]);
  src.format = "raw";
  src.sceneFile = (vs::fuzz::scratchDir() / "scene.json").string();
  vs::RawGrid grid;
  try {
    grid = vs::loadRawGrid(src);
  } catch (const vs::InputError&) {
    return 0;
  }
  vs::fuzz::checkLoadedGrid(grid);
  return 0;
}
