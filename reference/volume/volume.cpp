// Voxel types, validation, windowing and the format dispatch of the volume loaders.
#include "volume/volume.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <system_error>

#include "base/error.h"

namespace vs {
namespace fs = std::filesystem;

const char* voxelTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return "uint8";
    case VoxelType::UInt16:
      return "uint16";
    case VoxelType::Float32:
      return "float32";
  }
  return "unknown";
}

std::optional<VoxelType> parseVoxelType(const std::string& name) {
  if (name == "uint8") return VoxelType::UInt8;
  if (name == "uint16") return VoxelType::UInt16;
  if (name == "float32") return VoxelType::Float32;
  return std::nullopt;
}

size_t voxelTypeBytes(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return 1;
    case VoxelType::UInt16:
      return 2;
    case VoxelType::Float32:
      return 4;
  }
  return 0;
}

void checkDims(const ivec3& dims, const std::string& file, const std::string& field) {
  const std::string shown = fmt::format("{}x{}x{}", dims.x, dims.y, dims.z);
  static const char* kAxis[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 1)
      throw InputError(
          file, field,
          fmt::format("dims {}: {} is {}, must be at least 1", shown, kAxis[a], dims[a]));
    if (dims[a] > kMaxVolumeAxis)
      throw InputError(file, field,
                       fmt::format("dims {}: {} is {}, above the limit of {} per axis", shown,
                                   kAxis[a], dims[a], kMaxVolumeAxis));
  }
  // Each axis is <= 2^14 here, so the product fits in 64 bits.
  const uint64_t voxels = uint64_t(dims.x) * uint64_t(dims.y) * uint64_t(dims.z);
  if (voxels > kMaxVolumeVoxels)
    throw InputError(
        file, field,
        fmt::format("dims {}: {} voxels, above the limit of {}", shown, voxels, kMaxVolumeVoxels));
}

void checkFinite(const RawGrid& grid, const std::string& file) {
  if (!std::isfinite(grid.outside))
    throw InputError(
        file, "background",
        fmt::format("the value outside the data is {}; it must be finite", grid.outside));
  const auto bad = std::find_if(grid.values.begin(), grid.values.end(),
                                [](float v) { return !std::isfinite(v); });
  if (bad == grid.values.end()) return;
  const size_t i = size_t(bad - grid.values.begin());
  const ivec3 sd = grid.storedDims();
  const size_t nx = size_t(std::max(sd.x, 1)), ny = size_t(std::max(sd.y, 1));
  const size_t x = i % nx + size_t(grid.windowLo.x), y = (i / nx) % ny + size_t(grid.windowLo.y),
               z = i / (nx * ny) + size_t(grid.windowLo.z);
  throw InputError(file, "data",
                   fmt::format("voxel ({},{},{}) is {}; every voxel must be finite", x, y, z,
                               std::isnan(*bad) ? "nan" : (*bad > 0 ? "inf" : "-inf")));
}

void checkWindow(glm::dvec2 window) {
  if (!std::isfinite(window.x) || !std::isfinite(window.y) || !(window.y > window.x))
    throw InputError(
        "", "volume.window",
        fmt::format("window [{}, {}] must be finite with lo < hi", window.x, window.y));
}

Volume applyWindow(const RawGrid& grid, glm::dvec2 window) {
  checkWindow(window);
  Volume vol;
  vol.dims = grid.dims;
  vol.spacing = grid.spacing;
  vol.windowLo = grid.windowLo;
  vol.windowDims = grid.storedDims();
  vol.intensity.resize(grid.values.size());
  std::transform(grid.values.begin(), grid.values.end(), vol.intensity.begin(),
                 IntensityWindow(window));
  return vol;
}

glm::dvec2 defaultWindow(const RawGrid& grid) {
  switch (grid.type) {
    case VoxelType::UInt8:
      return {0.0, 255.0};
    case VoxelType::UInt16:
      return {0.0, 65535.0};
    case VoxelType::Float32:
      break;
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  // A cropped grid's voxels outside its window hold `outside`.
  if (grid.storedDims() != grid.dims) lo = hi = double(grid.outside);
  for (float v : grid.values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, double(v));
    hi = std::max(hi, double(v));
  }
  if (!(lo <= hi)) return {0.0, 1.0};  // no finite data at all
  // Constant data: a window of width 1 above it, or of width |lo| where lo + 1 rounds to lo
  // (|lo| >= 2^53), so that lo < hi always holds and the data maps to intensity 0.
  if (lo == hi) return {lo, lo + 1.0 > lo ? lo + 1.0 : lo + std::abs(lo)};
  return {lo, hi};
}

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string formatFromExtension(const std::string& path, const std::string& sceneFile) {
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext == ".vdb") return "vdb";
  if (ext == ".raw") return "raw";
  if (ext == ".dat") return "dat";
  if (ext == ".nrrd" || ext == ".nhdr") return "nrrd";
  throw InputError(sceneFile.empty() ? path : sceneFile, "volume.format",
                   fmt::format("cannot tell the format of '{}' from its extension '{}' "
                               "(known: .vdb, .raw, .dat, .nrrd, .nhdr); set volume.format",
                               path, ext));
}

}  // namespace

RawGrid loadRawGrid(const VolumeSource& src) {
  const std::string& scene = src.sceneFile;
  if (src.file.empty())
    throw InputError(scene, "volume.file",
                     src.builtin.empty()
                         ? "no volume file given"
                         : "builtin volume '" + src.builtin + "' is generated, not loaded");
  const std::string& path = src.file;
  std::string format = lower(src.format.empty() ? std::string("auto") : src.format);
  if (format == "auto") format = formatFromExtension(path, scene);
  if (format != "vdb" && format != "raw" && format != "dat" && format != "nrrd")
    throw InputError(scene.empty() ? path : scene, "volume.format",
                     "unknown format '" + src.format + "' (auto, vdb, raw, dat, nrrd)");

  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, "volume.file", "file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "volume.file", "not a regular file");

  RawGrid grid;
  if (format == "vdb")
    grid = readVdb(path, src.grid, src.cropToContent);
  else if (format == "raw")
    grid = readRawAuto(src);
  else if (format == "dat")
    grid = readDat(path);
  else
    grid = readNrrd(path);

  checkDims(grid.dims, path, "volume.dims");
  const ivec3 sd = grid.storedDims();
  const size_t voxels = size_t(sd.x) * size_t(sd.y) * size_t(sd.z);
  if (grid.values.size() != voxels)
    throw InputError(path, "volume.dims",
                     fmt::format("loader produced {} values for dims {}x{}x{}", grid.values.size(),
                                 sd.x, sd.y, sd.z));
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(grid.spacing[a]) || !(grid.spacing[a] > 0.0))
      throw InputError(path, "spacing",
                       fmt::format("spacing {}x{}x{} must be positive and finite", grid.spacing.x,
                                   grid.spacing.y, grid.spacing.z));
  checkFinite(grid, path);
  return grid;
}

}  // namespace vs
