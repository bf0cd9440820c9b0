// Raw, Voreen .dat and NRRD readers and writers. Every header is parsed with checked conversions
// so a malformed or binary file becomes an InputError, never a crash or a huge allocation.
#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string_view>
#include <system_error>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/memory_limit.h"
#include "volume/volume.h"

namespace vs {
namespace fs = std::filesystem;

static_assert(std::endian::native == std::endian::little,
              "the loaders assume a little-endian host");

namespace {

// Headers are small; anything bigger is not a header, and capping it bounds memory on garbage.
constexpr size_t kMaxHeaderBytes = size_t(1) << 20;

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string_view trim(std::string_view s) {
  const auto space = [](char c) { return std::isspace(static_cast<unsigned char>(c)) != 0; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

// File text quoted in a message: printable, and short.
std::string quote(std::string_view s) {
  std::string out = "'";
  for (char c : s.substr(0, 60)) out += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  return out + (s.size() > 60 ? "...'" : "'");
}

std::vector<std::string_view> splitWords(std::string_view s) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    size_t j = i;
    while (j < s.size() && !std::isspace(static_cast<unsigned char>(s[j]))) ++j;
    if (j > i) words.push_back(s.substr(i, j - i));
    i = j;
  }
  return words;
}

template <typename T>
std::optional<T> parseNumber(std::string_view s) {
  s = trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);  // from_chars rejects a leading '+'
  T value{};
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

// Exactly `n` whitespace-separated numbers.
template <typename T>
std::optional<std::vector<T>> parseNumbers(std::string_view s, size_t n) {
  const auto words = splitWords(s);
  if (words.size() != n) return std::nullopt;
  std::vector<T> out;
  for (auto w : words) {
    const auto v = parseNumber<T>(w);
    if (!v) return std::nullopt;
    out.push_back(*v);
  }
  return out;
}

uint64_t byteCount(const ivec3& dims, VoxelType type) {
  return uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z) * voxelTypeBytes(type);
}

std::string dimsText(const ivec3& dims, VoxelType type) {
  return fmt::format("{}x{}x{} {}", dims.x, dims.y, dims.z, voxelTypeName(type));
}

std::string sizeMismatch(uint64_t actual, const ivec3& dims, VoxelType type,
                         std::string_view what = "dims") {
  return fmt::format("size {} bytes does not match {} {} ({} bytes)", actual, what,
                     dimsText(dims, type), byteCount(dims, type));
}

// Reads `count` bytes at `offset`; the caller has checked the file is at least that long.
std::vector<uint8_t> readBlock(const std::string& path, uint64_t offset, uint64_t count,
                               const std::string& errFile, const std::string& field) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(errFile, field, "cannot open '" + path + "'");
  std::vector<uint8_t> bytes(count);
  in.seekg(std::streamoff(offset));
  in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(count));
  if (!in || uint64_t(in.gcount()) != count)
    throw InputError(errFile, field, fmt::format("read of '{}' ended early", path));
  return bytes;
}

uint64_t fileSize(const std::string& path, const std::string& errFile, const std::string& field) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    throw InputError(
        errFile, field,
        path == errFile ? std::string("file not found") : "data file '" + path + "' not found");
  if (!fs::is_regular_file(path, ec))
    throw InputError(errFile, field, "'" + path + "' is not a regular file");
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) throw InputError(errFile, field, "cannot read size of '" + path + "': " + ec.message());
  return uint64_t(size);
}

// The whole of a small text header file, refusing anything that cannot be a header.
std::string readHeaderFile(const std::string& path, size_t maxBytes) {
  const uint64_t size = fileSize(path, path, "volume.file");
  const auto bytes = readBlock(path, 0, std::min<uint64_t>(size, maxBytes), path, "volume.file");
  return std::string(bytes.begin(), bytes.end());
}

void decode(const uint8_t* src, size_t n, VoxelType type, bool bigEndian, float* dst) {
  switch (type) {
    case VoxelType::UInt8:
      for (size_t i = 0; i < n; ++i) dst[i] = float(src[i]);
      break;
    case VoxelType::UInt16:
      for (size_t i = 0; i < n; ++i) {
        uint16_t v;
        std::memcpy(&v, src + 2 * i, 2);
        if (bigEndian) v = uint16_t((v >> 8) | (v << 8));
        dst[i] = float(v);
      }
      break;
    case VoxelType::Float32:
      for (size_t i = 0; i < n; ++i) {
        uint32_t v;
        std::memcpy(&v, src + 4 * i, 4);
        if (bigEndian) v = __builtin_bswap32(v);
        dst[i] = std::bit_cast<float>(v);
      }
      break;
  }
}

RawGrid decodeGrid(const std::vector<uint8_t>& bytes, const ivec3& dims, VoxelType type,
                   bool bigEndian) {
  RawGrid grid;
  grid.dims = dims;
  grid.type = type;
  grid.values.resize(bytes.size() / voxelTypeBytes(type));
  decode(bytes.data(), grid.values.size(), type, bigEndian, grid.values.data());
  return grid;
}

std::vector<uint8_t> encode(const RawGrid& grid, bool bigEndian) {
  const size_t n = grid.values.size();
  std::vector<uint8_t> out(n * voxelTypeBytes(grid.type));
  // Integer types round and clamp; NaN becomes 0 rather than undefined behaviour.
  const auto toInt = [](float v, float hi) {
    return std::isnan(v) ? 0.0f : std::nearbyint(std::clamp(v, 0.0f, hi));
  };
  for (size_t i = 0; i < n; ++i) {
    const float v = grid.values[i];
    switch (grid.type) {
      case VoxelType::UInt8:
        out[i] = uint8_t(toInt(v, 255.0f));
        break;
      case VoxelType::UInt16: {
        uint16_t u = uint16_t(toInt(v, 65535.0f));
        if (bigEndian) u = uint16_t((u >> 8) | (u << 8));
        std::memcpy(&out[2 * i], &u, 2);
        break;
      }
      case VoxelType::Float32: {
        uint32_t u = std::bit_cast<uint32_t>(v);
        if (bigEndian) u = __builtin_bswap32(u);
        std::memcpy(&out[4 * i], &u, 4);
        break;
      }
    }
  }
  return out;
}

// Raw voxels of a data file that must hold exactly dims * type bytes from `offset` on.
RawGrid readRawData(const std::string& dataPath, const std::string& errFile,
                    const std::string& fileField, const std::string& sizeField, const ivec3& dims,
                    VoxelType type, bool bigEndian, uint64_t offset = 0) {
  checkDims(dims, errFile, sizeField);
  const uint64_t size = fileSize(dataPath, errFile, fileField);
  const uint64_t have = size >= offset ? size - offset : 0;
  if (have != byteCount(dims, type)) {
    const std::string prefix = dataPath == errFile ? "" : "data file '" + dataPath + "' ";
    throw InputError(errFile, sizeField, prefix + sizeMismatch(have, dims, type));
  }
  checkVolumeMemory(dims, errFile, sizeField);
  return decodeGrid(readBlock(dataPath, offset, have, errFile, fileField), dims, type, bigEndian);
}

void validateForWrite(const std::string& path, const RawGrid& grid) {
  checkDims(grid.dims, path, "dims");
  const uint64_t voxels = uint64_t(grid.dims.x) * uint64_t(grid.dims.y) * uint64_t(grid.dims.z);
  if (grid.values.size() != voxels)
    throw InputError(path, "dims",
                     fmt::format("{} values do not fill dims {}x{}x{}", grid.values.size(),
                                 grid.dims.x, grid.dims.y, grid.dims.z));
}

void writeParts(const AtomicFile& file, std::initializer_list<std::string_view> parts) {
  std::ofstream out(file.tempPath(), std::ios::binary | std::ios::trunc);
  if (!out)
    throw InputError(file.targetPath(), "output",
                     "cannot create temporary file '" + file.tempPath() + "'");
  for (std::string_view p : parts) out.write(p.data(), std::streamsize(p.size()));
  out.close();
  if (!out) throw InputError(file.targetPath(), "output", "write failed");
}

std::string_view asText(const std::vector<uint8_t>& bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

std::string spacingText(const glm::dvec3& s) {
  return fmt::format("{} {} {}", s.x, s.y, s.z);  // shortest text that reads back exactly
}

// Splits text into lines, dropping a trailing '\r'.
std::vector<std::string_view> splitLines(std::string_view text) {
  std::vector<std::string_view> lines;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

// Parses `name_WxHxD_type` (type optional) at the end of a file stem. Returns false when the
// name has dims that do not fit an int.
bool parseRawName(const std::string& stem, std::optional<ivec3>& dims,
                  std::optional<VoxelType>& type) {
  std::vector<std::string_view> parts;
  std::string_view s = stem;
  for (size_t pos; (pos = s.find('_')) != std::string_view::npos; s.remove_prefix(pos + 1))
    parts.push_back(s.substr(0, pos));
  parts.push_back(s);
  if (parts.size() < 2) return true;
  size_t dimsPart = parts.size() - 1;
  if (const auto t = parseVoxelType(std::string(parts.back()))) {
    type = t;
    --dimsPart;
  }
  std::string_view d = parts[dimsPart];
  ivec3 out;
  for (int a = 0; a < 3; ++a) {
    const size_t x = a < 2 ? d.find('x') : d.size();
    if (x == std::string_view::npos) return true;
    const std::string_view digits = d.substr(0, x);
    if (digits.empty() ||
        !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return true;
    const auto v = parseNumber<int>(digits);
    if (!v) return false;
    out[a] = *v;
    d.remove_prefix(std::min(d.size(), x + 1));
  }
  dims = out;
  return true;
}

}  // namespace

RawGrid readRaw(const std::string& path, ivec3 dims, VoxelType type, bool bigEndian) {
  return readRawData(path, path, "volume.file", "volume.dims", dims, type, bigEndian);
}

RawGrid readRawAuto(const VolumeSource& src) {
  const std::string& path = src.file;
  const std::string& scene = src.sceneFile.empty() ? path : src.sceneFile;
  if (path.empty()) throw InputError(scene, "volume.file", "no raw file given");
  std::optional<ivec3> dims;
  std::optional<VoxelType> type;
  const bool nameOk = parseRawName(fs::path(path).stem().string(), dims, type);

  if (src.dims != ivec3(0))
    dims = src.dims;
  else if (!nameOk)
    throw InputError(path, "volume.dims",
                     fmt::format("a dimension in the file name is above the limit of {} per axis",
                                 kMaxVolumeAxis));
  if (!src.type.empty()) {
    type = parseVoxelType(src.type);
    if (!type)
      throw InputError(scene, "volume.type",
                       "unknown voxel type '" + src.type + "' (uint8, uint16, float32)");
  }
  const std::string endian = lower(src.endian);
  if (endian != "little" && endian != "big" && !endian.empty())
    throw InputError(scene, "volume.endian", "unknown endian '" + src.endian + "' (little, big)");
  if (!dims)
    throw InputError(path, "volume.dims",
                     "no dims given and the file name does not match name_WxHxD_type.raw");
  if (!type)
    throw InputError(path, "volume.type",
                     "no voxel type given and the file name does not end in _uint8, _uint16 or "
                     "_float32");
  return readRaw(path, *dims, *type, endian == "big");
}

void writeRaw(const std::string& path, const RawGrid& grid, bool bigEndian) {
  validateForWrite(path, grid);
  AtomicFile file(path);
  const auto bytes = encode(grid, bigEndian);
  writeParts(file, {asText(bytes)});
  file.commit();
}

// ---- Voreen .dat --------------------------------------------------------------------------

RawGrid readDat(const std::string& path) {
  const std::string text = readHeaderFile(path, kMaxHeaderBytes + 1);
  if (text.size() > kMaxHeaderBytes)
    throw InputError(path, "volume.file", "too large for a .dat header; is it the raw file?");

  std::map<std::string, std::string> keys;
  int lineNo = 0;
  for (std::string_view line : splitLines(text)) {
    ++lineNo;
    line = trim(line);
    if (line.empty() || line.front() == '#') continue;
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos)
      throw InputError(path, fmt::format("line {}", lineNo),
                       "expected 'Key: value', got " + quote(line));
    const std::string key = lower(trim(line.substr(0, colon)));
    if (!keys.emplace(key, std::string(trim(line.substr(colon + 1)))).second)
      throw InputError(path, std::string(trim(line.substr(0, colon))),
                       fmt::format("duplicate key (line {})", lineNo));
  }
  const auto require = [&](const char* key, const char* shown) -> const std::string& {
    const auto it = keys.find(key);
    if (it == keys.end() || it->second.empty())
      throw InputError(path, shown, "missing required key");
    return it->second;
  };

  const std::string& objectFile = require("objectfilename", "ObjectFileName");
  const std::string& resolution = require("resolution", "Resolution");
  const std::string& format = require("format", "Format");

  const auto res = parseNumbers<int>(resolution, 3);
  if (!res) throw InputError(path, "Resolution", "expected 3 integers, got " + quote(resolution));
  const ivec3 dims((*res)[0], (*res)[1], (*res)[2]);

  std::optional<VoxelType> type;
  const std::string fmtName = lower(format);
  if (fmtName == "uchar") type = VoxelType::UInt8;
  if (fmtName == "ushort") type = VoxelType::UInt16;
  if (fmtName == "float") type = VoxelType::Float32;
  if (!type)
    throw InputError(path, "Format",
                     "unsupported format " + quote(format) + " (UCHAR, USHORT, FLOAT)");

  if (const auto it = keys.find("objectmodel"); it != keys.end() && it->second != "I")
    throw InputError(path, "ObjectModel",
                     "unsupported object model " + quote(it->second) + " (only I)");

  glm::dvec3 spacing(1.0);
  bool spacingFromFile = false;
  if (const auto it = keys.find("slicethickness"); it != keys.end()) {
    const auto s = parseNumbers<double>(it->second, 3);
    if (!s ||
        !std::all_of(s->begin(), s->end(), [](double v) { return std::isfinite(v) && v > 0.0; }))
      throw InputError(path, "SliceThickness",
                       "expected 3 positive numbers, got " + quote(it->second));
    spacing = glm::dvec3((*s)[0], (*s)[1], (*s)[2]);
    spacingFromFile = true;
  }

  const std::string rawPath = (fs::path(path).parent_path() / objectFile).string();
  RawGrid grid = readRawData(rawPath, path, "ObjectFileName", "Resolution", dims, *type, false);
  grid.spacing = spacing;
  grid.spacingFromFile = spacingFromFile;
  return grid;
}

void writeDat(const std::string& datPath, const RawGrid& grid) {
  validateForWrite(datPath, grid);
  const fs::path dat(datPath);
  const std::string rawName = dat.stem().string() + ".raw";
  const fs::path rawPath = dat.parent_path() / rawName;
  if (rawPath == dat)
    throw InputError(datPath, "output", "the .dat path would be overwritten by its raw file");
  static const char* kFormat[] = {"UCHAR", "USHORT", "FLOAT"};
  const std::string header = fmt::format(
      "ObjectFileName: {}\nTaggedFileName: ---\nResolution: {} {} {}\nSliceThickness: {}\n"
      "Format: {}\nObjectModel: I\nGridType: EQUIDISTANT\n",
      rawName, grid.dims.x, grid.dims.y, grid.dims.z, spacingText(grid.spacing),
      kFormat[int(grid.type)]);

  // The header first, so an unwritable target is reported under the name the caller gave.
  AtomicFile datFile(datPath);
  AtomicFile rawFile(rawPath.string());
  const auto bytes = encode(grid, false);
  writeParts(rawFile, {asText(bytes)});
  writeParts(datFile, {header});
  rawFile.commit();
  datFile.commit();
}

// ---- NRRD ---------------------------------------------------------------------------------

namespace {

std::optional<VoxelType> parseNrrdType(const std::string& t) {
  static const std::map<std::string, VoxelType> kTypes = {{"uchar", VoxelType::UInt8},
                                                          {"unsigned char", VoxelType::UInt8},
                                                          {"uint8", VoxelType::UInt8},
                                                          {"uint8_t", VoxelType::UInt8},
                                                          {"ushort", VoxelType::UInt16},
                                                          {"unsigned short", VoxelType::UInt16},
                                                          {"unsigned short int", VoxelType::UInt16},
                                                          {"uint16", VoxelType::UInt16},
                                                          {"uint16_t", VoxelType::UInt16},
                                                          {"float", VoxelType::Float32}};
  const auto it = kTypes.find(t);
  return it == kTypes.end() ? std::nullopt : std::optional<VoxelType>(it->second);
}

// "(1,0,0) (0,2,0) (0,0,3)" -> the three vector lengths.
std::optional<glm::dvec3> parseSpaceDirections(std::string_view s) {
  glm::dvec3 lengths;
  for (int a = 0; a < 3; ++a) {
    s = trim(s);
    if (s.empty() || s.front() != '(') return std::nullopt;
    const size_t close = s.find(')');
    if (close == std::string_view::npos) return std::nullopt;
    std::string_view inner = s.substr(1, close - 1);
    s.remove_prefix(close + 1);
    double sum = 0.0;
    int count = 0;
    while (true) {
      const size_t comma = inner.find(',');
      const auto v = parseNumber<double>(inner.substr(0, comma));
      if (!v || !std::isfinite(*v)) return std::nullopt;
      sum += *v * *v;
      ++count;
      if (comma == std::string_view::npos) break;
      inner.remove_prefix(comma + 1);
    }
    if (count < 1 || !(sum > 0.0)) return std::nullopt;
    lengths[a] = std::sqrt(sum);
  }
  if (!trim(s).empty()) return std::nullopt;
  return lengths;
}

// Deflate codes a match of 258 bytes in no fewer than 2 bits, so a stream expands at most
// 1032:1 (zlib's documented bound): a body shorter than expected / 1032 cannot hold the sizes.
constexpr uint64_t kMaxDeflateRatio = 1032;
// The output grows as data arrives, from this size up by doubling, so a header's sizes alone
// never allocate memory that the data does not fill.
constexpr uint64_t kInflateFirstBytes = uint64_t(1) << 24;

// Inflates a gzip or zlib stream that must decompress to exactly `expected` bytes.
std::vector<uint8_t> inflateExact(const std::vector<uint8_t>& in, uint64_t expected,
                                  const std::string& path, const ivec3& dims, VoxelType type) {
  if (expected / kMaxDeflateRatio > in.size())
    throw InputError(path, "sizes",
                     fmt::format("{} bytes of gzip data cannot hold sizes {} ({} bytes): deflate "
                                 "expands at most {}:1",
                                 in.size(), dimsText(dims, type), expected, kMaxDeflateRatio));
  z_stream zs{};
  if (inflateInit2(&zs, 15 + 32) != Z_OK)  // 15 + 32: auto-detect a gzip or zlib header
    throw InputError(path, "encoding", "cannot initialise zlib");
  struct End {
    z_stream* zs;
    ~End() { inflateEnd(zs); }
  } end{&zs};

  constexpr uint64_t kChunk = uint64_t(1) << 30;  // zlib counts in 32-bit unsigned
  std::vector<uint8_t> out;
  std::vector<uint8_t> scratch;
  uint64_t inPos = 0, produced = 0, extra = 0;
  // Counting an oversized stream to the end could take long on a zip bomb; stop at a bound.
  const uint64_t countLimit = expected + (uint64_t(1) << 28);
  while (true) {
    if (zs.avail_in == 0 && inPos < in.size()) {
      const uint64_t c = std::min<uint64_t>(in.size() - inPos, kChunk);
      zs.next_in = const_cast<Bytef*>(in.data() + inPos);
      zs.avail_in = uInt(c);
      inPos += c;
    }
    const bool overflow = produced >= expected;
    if (overflow) {
      scratch.resize(1 << 16);
      zs.next_out = scratch.data();
      zs.avail_out = uInt(scratch.size());
    } else {
      if (produced == out.size())
        out.resize(std::min(expected, std::max(2 * out.size(), size_t(kInflateFirstBytes))));
      zs.next_out = out.data() + produced;
      zs.avail_out = uInt(std::min<uint64_t>(out.size() - produced, kChunk));
    }
    const uInt before = zs.avail_out;
    const int ret = inflate(&zs, Z_NO_FLUSH);
    (overflow ? extra : produced) += before - zs.avail_out;
    if (ret == Z_STREAM_END) break;
    if (ret == Z_BUF_ERROR && zs.avail_in == 0 && inPos >= in.size())
      throw InputError(path, "encoding",
                       fmt::format("gzip stream is truncated ({} of {} bytes decompressed)",
                                   produced + extra, expected));
    if (ret != Z_OK && ret != Z_BUF_ERROR)
      throw InputError(path, "encoding",
                       std::string("gzip data is corrupt: ") + (zs.msg ? zs.msg : "zlib error"));
    if (produced + extra > countLimit)
      throw InputError(path, "sizes",
                       fmt::format("decompressed size is more than {} bytes; sizes {} needs {} "
                                   "bytes",
                                   produced + extra, dimsText(dims, type), expected));
  }
  if (produced + extra != expected)
    throw InputError(path, "sizes",
                     "decompressed " + sizeMismatch(produced + extra, dims, type, "sizes"));
  return out;
}

std::vector<uint8_t> deflateGzip(std::string_view in, const std::string& path) {
  z_stream zs{};
  // 15 + 16: a gzip wrapper, which every NRRD reader understands.
  if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw InputError(path, "output", "cannot initialise zlib");
  struct End {
    z_stream* zs;
    ~End() { deflateEnd(zs); }
  } end{&zs};
  constexpr uint64_t kChunk = uint64_t(1) << 30;
  std::vector<uint8_t> out;
  std::vector<uint8_t> buf(1 << 20);
  uint64_t inPos = 0;
  int ret = Z_OK;
  while (ret != Z_STREAM_END) {
    if (zs.avail_in == 0 && inPos < in.size()) {
      const uint64_t c = std::min<uint64_t>(in.size() - inPos, kChunk);
      zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data() + inPos));
      zs.avail_in = uInt(c);
      inPos += c;
    }
    zs.next_out = buf.data();
    zs.avail_out = uInt(buf.size());
    ret = deflate(&zs, inPos >= in.size() ? Z_FINISH : Z_NO_FLUSH);
    if (ret == Z_STREAM_ERROR) throw InputError(path, "output", "zlib deflate failed");
    out.insert(out.end(), buf.data(), buf.data() + (buf.size() - zs.avail_out));
  }
  return out;
}

// The first line names the format and its version, NRRD0001 to NRRD0005.
void checkNrrdMagic(const std::string& path, const std::string& text) {
  const std::string_view magic =
      trim(std::string_view(text).substr(0, std::min<size_t>(text.find('\n'), 64)));
  if (magic.size() != 8 || magic.substr(0, 7) != "NRRD000" || magic[7] < '1' || magic[7] > '5')
    throw InputError(path, "magic",
                     "not a NRRD file: expected NRRD0001..NRRD0005, got " + quote(magic));
}

// The header's lines, and where attached data would begin.
struct NrrdHeaderText {
  std::string_view header;
  std::optional<uint64_t> dataOffset;  // bytes into the file; none without a blank line
};

// The header ends at the first blank line; attached data follows it.
NrrdHeaderText splitNrrdHeader(const std::string& path, const std::string& text,
                               uint64_t fileBytes) {
  NrrdHeaderText out{text, std::nullopt};
  for (size_t pos = 0; pos < text.size();) {
    size_t nl = text.find('\n', pos);
    if (nl == std::string::npos) break;
    std::string_view line(text.data() + pos, nl - pos);
    if (line.empty() || line == "\r") {
      out.header = std::string_view(text.data(), pos);
      out.dataOffset = nl + 1;
      break;
    }
    pos = nl + 1;
  }
  if (!out.dataOffset && fileBytes > kMaxHeaderBytes)
    throw InputError(path, "header", "no blank line ends the header within its first 1 MiB");
  return out;
}

// The header's "field: value" lines by lower-case name, after the magic line; comments and
// "key:=value" lines are skipped.
class NrrdFields {
 public:
  NrrdFields(const std::string& path, std::string_view header) : path_(path) {
    const auto lines = splitLines(header);
    for (size_t i = 1; i < lines.size(); ++i) add(lines[i], i + 1);
  }

  const std::string& path() const { return path_; }

  const std::string* find(const std::string& name) const {
    const auto it = values_.find(name);
    return it == values_.end() ? nullptr : &it->second;
  }

  const std::string& require(const std::string& name) const {
    if (const std::string* v = find(name)) return *v;
    throw InputError(path_, name, "missing required field");
  }

 private:
  void add(std::string_view line, size_t lineNo) {
    if (line.empty() || line.front() == '#') return;
    const size_t sep = line.find(": ");
    const size_t kv = line.find(":=");
    if (kv != std::string_view::npos && (sep == std::string_view::npos || kv < sep)) return;
    if (sep == std::string_view::npos)
      throw InputError(path_, fmt::format("line {}", lineNo),
                       "expected 'field: value', got " + quote(line));
    const std::string name = lower(trim(line.substr(0, sep)));
    if (!values_.emplace(name, std::string(trim(line.substr(sep + 2)))).second)
      throw InputError(path_, name, fmt::format("duplicate field (line {})", lineNo));
  }

  const std::string& path_;
  std::map<std::string, std::string> values_;
};

// What the header says about the voxels' bytes.
struct NrrdLayout {
  VoxelType type = VoxelType::UInt8;
  ivec3 dims{0};
  std::string encoding;  // raw, gzip or gz
  bool bigEndian = false;
};

VoxelType nrrdType(const NrrdFields& fields) {
  const std::string typeName = lower(fields.require("type"));
  const auto type = parseNrrdType(typeName);
  if (!type)
    throw InputError(fields.path(), "type",
                     "unsupported type " + quote(typeName) + " (uchar, ushort, float)");
  return *type;
}

// The dimension (3 only) and the sizes, checked against the volume limits.
ivec3 nrrdSizes(const NrrdFields& fields) {
  const std::string& path = fields.path();
  const std::string& dimText = fields.require("dimension");
  const auto dimension = parseNumber<int>(dimText);
  if (!dimension) throw InputError(path, "dimension", "not an integer: " + quote(dimText));
  if (*dimension != 3)
    throw InputError(path, "dimension",
                     fmt::format("dimension {} is not supported; volumes must be 3D", *dimension));

  const std::string& sizesText = fields.require("sizes");
  const auto sizes = parseNumbers<int>(sizesText, 3);
  if (!sizes) throw InputError(path, "sizes", "expected 3 integers, got " + quote(sizesText));
  const ivec3 dims((*sizes)[0], (*sizes)[1], (*sizes)[2]);
  checkDims(dims, path, "sizes");
  checkVolumeMemory(dims, path, "sizes");
  return dims;
}

std::string nrrdEncoding(const NrrdFields& fields) {
  const std::string encoding = lower(fields.require("encoding"));
  if (encoding != "raw" && encoding != "gzip" && encoding != "gz")
    throw InputError(fields.path(), "encoding",
                     "unsupported encoding " + quote(encoding) + " (raw, gzip)");
  return encoding;
}

bool nrrdBigEndian(const NrrdFields& fields, VoxelType type) {
  // Binary multi-byte data is ambiguous without a byte order, whatever the compression.
  if (const std::string* e = fields.find("endian")) {
    const std::string v = lower(*e);
    if (v != "little" && v != "big")
      throw InputError(fields.path(), "endian", "expected little or big, got " + quote(*e));
    return v == "big";
  }
  if (voxelTypeBytes(type) > 1)
    throw InputError(fields.path(), "endian", "missing required field for a multi-byte type");
  return false;
}

// The header fields that say how the voxels are stored, checked in the order they are read.
NrrdLayout nrrdLayout(const NrrdFields& fields) {
  NrrdLayout layout;
  layout.type = nrrdType(fields);
  layout.dims = nrrdSizes(fields);
  layout.encoding = nrrdEncoding(fields);
  layout.bigEndian = nrrdBigEndian(fields, layout.type);
  return layout;
}

// Skipped bytes or lines before the data are not read; only a skip of 0 is accepted.
void checkNrrdSkips(const NrrdFields& fields) {
  for (const char* skip : {"byte skip", "byteskip", "line skip", "lineskip"})
    if (const std::string* v = fields.find(skip); v && parseNumber<long long>(*v) != 0)
      throw InputError(fields.path(), skip, "only 0 is supported, got " + quote(*v));
}

// World units per voxel from "spacings" or else "space directions"; none when neither is given.
std::optional<glm::dvec3> nrrdSpacing(const NrrdFields& fields) {
  if (const std::string* s = fields.find("spacings")) {
    const auto v = parseNumbers<double>(*s, 3);
    if (!v ||
        !std::all_of(v->begin(), v->end(), [](double x) { return std::isfinite(x) && x > 0.0; }))
      throw InputError(fields.path(), "spacings", "expected 3 positive numbers, got " + quote(*s));
    return glm::dvec3((*v)[0], (*v)[1], (*v)[2]);
  }
  if (const std::string* d = fields.find("space directions")) {
    const auto v = parseSpaceDirections(*d);
    if (!v)
      throw InputError(fields.path(), "space directions",
                       "expected three non-zero vectors like (1,0,0), got " + quote(*d));
    return *v;
  }
  return std::nullopt;
}

// Where the voxels are: a detached data file beside the header, or the header's own file.
struct NrrdDataSource {
  std::string path;
  uint64_t offset = 0;  // bytes into `path`
};

NrrdDataSource nrrdDataSource(const NrrdFields& fields, std::optional<uint64_t> attachedOffset) {
  const std::string& path = fields.path();
  const std::string* dataFile = fields.find("data file");
  if (dataFile && fields.find("datafile"))
    throw InputError(path, "data file", "duplicate field (also given as 'datafile')");
  if (!dataFile) dataFile = fields.find("datafile");
  if (dataFile) {
    if (dataFile->starts_with("LIST") || splitWords(*dataFile).size() != 1)
      throw InputError(path, "data file",
                       "only a single detached data file is supported, got " + quote(*dataFile));
    return {(fs::path(path).parent_path() / *dataFile).string(), 0};
  }
  if (attachedOffset) return {path, *attachedOffset};
  throw InputError(path, "data file", "no data file field and no blank line before attached data");
}

// The voxels, read from `data` and decoded (raw) or inflated first (gzip); the decoded bytes
// must match the sizes exactly.
RawGrid readNrrdVoxels(const std::string& path, const NrrdDataSource& data,
                       const NrrdLayout& layout) {
  const uint64_t size = fileSize(data.path, path, "data file");
  const uint64_t have = size >= data.offset ? size - data.offset : 0;
  const ivec3& dims = layout.dims;
  if (layout.encoding == "raw") {
    if (have != byteCount(dims, layout.type))
      throw InputError(path, "sizes", "data " + sizeMismatch(have, dims, layout.type, "sizes"));
    return decodeGrid(readBlock(data.path, data.offset, have, path, "data file"), dims, layout.type,
                      layout.bigEndian);
  }
  const auto packed = readBlock(data.path, data.offset, have, path, "data file");
  return decodeGrid(inflateExact(packed, byteCount(dims, layout.type), path, dims, layout.type),
                    dims, layout.type, layout.bigEndian);
}

}  // namespace

RawGrid readNrrd(const std::string& path) {
  const std::string text = readHeaderFile(path, kMaxHeaderBytes);
  const uint64_t fileBytes = fileSize(path, path, "volume.file");
  checkNrrdMagic(path, text);
  const NrrdHeaderText split = splitNrrdHeader(path, text, fileBytes);
  const NrrdFields fields(path, split.header);
  const NrrdLayout layout = nrrdLayout(fields);
  checkNrrdSkips(fields);
  const std::optional<glm::dvec3> spacing = nrrdSpacing(fields);
  RawGrid grid = readNrrdVoxels(path, nrrdDataSource(fields, split.dataOffset), layout);
  grid.spacing = spacing.value_or(glm::dvec3(1.0));
  grid.spacingFromFile = spacing.has_value();
  return grid;
}

void writeNrrd(const std::string& path, const RawGrid& grid, bool gzip) {
  validateForWrite(path, grid);
  const fs::path target(path);
  const bool detached = lower(target.extension().string()) == ".nhdr";
  static const char* kType[] = {"uchar", "ushort", "float"};
  std::string header = fmt::format(
      "NRRD0004\n# written by volshadow\ntype: {}\ndimension: 3\nsizes: {} {} {}\nspacings: {}\n"
      "encoding: {}\n",
      kType[int(grid.type)], grid.dims.x, grid.dims.y, grid.dims.z, spacingText(grid.spacing),
      gzip ? "gzip" : "raw");
  if (voxelTypeBytes(grid.type) > 1) header += "endian: little\n";

  const auto raw = encode(grid, false);
  std::vector<uint8_t> packed;
  if (gzip) packed = deflateGzip(asText(raw), path);
  const std::string_view payload = gzip ? asText(packed) : asText(raw);

  if (!detached) {
    AtomicFile file(path);
    writeParts(file, {header, "\n", payload});
    file.commit();
    return;
  }
  const std::string dataName = target.stem().string() + (gzip ? ".raw.gz" : ".raw");
  header += "data file: " + dataName + "\n";
  AtomicFile headerFile(path);
  AtomicFile dataFile((target.parent_path() / dataName).string());
  writeParts(dataFile, {payload});
  writeParts(headerFile, {header});
  dataFile.commit();
  headerFile.commit();
}

}  // namespace vs
