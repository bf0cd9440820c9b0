// Fuzz target: Voreen .dat headers and the raw file they name (readDat through loadRawGrid).
// Input: the header text (v.dat), then the bytes of v.raw, separated by a kPartSeparator line.
#include <cstdint>

#include "base/error.h"
#include "fuzz_util.h"
#include "fuzz_volume_check.h"
#include "volume/volume.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parts = vs::fuzz::splitParts(data, size, 2);
  vs::fuzz::clearScratch();
  vs::VolumeSource src;
  src.file = vs::fuzz::writeScratch("v.dat", parts[0]);
  vs::fuzz::writeScratch("v.raw", parts[1]);
  src.format = "dat";
  vs::RawGrid grid;
  try {
    grid = vs::loadRawGrid(src);
  } catch (const vs::InputError&) {
    return 0;
  }
  vs::fuzz::checkLoadedGrid(grid);
  return 0;
}
