// Fuzz target: NRRD headers with attached or detached, raw or gzip data (readNrrd through
// loadRawGrid). Input, separated by kPartSeparator lines: the file v.nrrd (header, blank line,
// attached data), the bytes of v.raw, and bytes the harness gzips into v.raw.gz, so that mutations
// reach the decompressed data and its size checks through a valid stream too.
#include <zlib.h>

#include <cstdint>

#include "base/error.h"
#include "fuzz_util.h"
#include "fuzz_volume_check.h"
#include "volume/volume.h"

namespace {

constexpr int kGzipWindowBits = 15 + 16;  // a gzip wrapper, as NRRD writers use
constexpr int kZlibMemLevel = 8;          // zlib's default

std::string gzip(const std::string& in) {
  z_stream zs{};
  if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, kGzipWindowBits, kZlibMemLevel,
                   Z_DEFAULT_STRATEGY) != Z_OK)
    std::abort();
  std::string out(deflateBound(&zs, uLong(in.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = uInt(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  if (deflate(&zs, Z_FINISH) != Z_STREAM_END) std::abort();
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto parts = vs::fuzz::splitParts(data, size, 3);
  vs::fuzz::clearScratch();
  vs::VolumeSource src;
  src.file = vs::fuzz::writeScratch("v.nrrd", parts[0]);
  if (!parts[1].empty()) vs::fuzz::writeScratch("v.raw", parts[1]);
  if (!parts[2].empty()) vs::fuzz::writeScratch("v.raw.gz", gzip(parts[2]));
  src.format = "nrrd";
  vs::RawGrid grid;
  try {
    grid = vs::loadRawGrid(src);
  } catch (const vs::InputError&) {
    return 0;
  }
  vs::fuzz::checkLoadedGrid(grid);
  return 0;
}
