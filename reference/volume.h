// @brief A scalar volume on a regular grid, its world placement, and the loaders for it.
//
// Index space: voxel (i,j,k) has its centre at texture coordinate ((i,j,k) + 0.5) / dims, as a GL
// 3D texture does. World space: the volume's box is centred on the origin with extent
// dims * spacing (world units, typically mm). `intensity` holds the windowed data in [0,1], the
// value the transfer function and the shadow threshold see.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "real.h"

namespace vs {

// Voxel storage types of raw-like files.
enum class VoxelType { UInt8, UInt16, Float32 };
const char* voxelTypeName(VoxelType t);
std::optional<VoxelType> parseVoxelType(const std::string& name);  // "uint8", "uint16", "float32"
size_t voxelTypeBytes(VoxelType t);

// Data as a file holds it, before windowing: values converted to float, x fastest.
struct RawGrid {
  ivec3 dims{0};
  glm::dvec3 spacing{1.0};  // world units per voxel, from the file if it says, else 1
  bool spacingFromFile = false;
  VoxelType type = VoxelType::Float32;
  std::vector<float> values;
};

// The windowed volume the renderer samples.
struct Volume {
  ivec3 dims{0};
  glm::dvec3 spacing{1.0};
  std::vector<float> intensity;  // x fastest, in [0,1]

  size_t index(int x, int y, int z) const {
    return size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * size_t(z));
  }
  float at(int x, int y, int z) const { return intensity[index(x, y, z)]; }
  size_t voxelCount() const { return size_t(dims.x) * size_t(dims.y) * size_t(dims.z); }
  // World-space box, centred on the origin.
  glm::dvec3 extentWorld() const { return glm::dvec3(dims) * spacing; }
  glm::dvec3 boxMinWorld() const { return -0.5 * extentWorld(); }
  glm::dvec3 boxMaxWorld() const { return 0.5 * extentWorld(); }
  double minSpacing() const { return std::min(spacing.x, std::min(spacing.y, spacing.z)); }
};

// Largest accepted volume: 2^31 voxels (8 GiB of float), and no axis above 16384.
constexpr int kMaxVolumeAxis = 16384;
constexpr uint64_t kMaxVolumeVoxels = uint64_t(1) << 31;

// Throws InputError (file, field) when dims are zero, negative or absurd.
void checkDims(const ivec3& dims, const std::string& file, const std::string& field);
// Throws InputError naming the first NaN or Inf voxel.
void checkFinite(const RawGrid& grid, const std::string& file);

// What the scene says about where the volume comes from (the scene's "volume" object).
struct VolumeSource {
  std::string file;               // path; empty for a built-in volume
  std::string builtin;            // name of a procedural volume
  std::string format = "auto";    // auto | vdb | raw | dat | nrrd
  std::string grid;               // VDB grid name; empty: the first float grid
  ivec3 dims{0};                  // raw: explicit dims (0: parse from the file name)
  std::string type;               // raw: uint8 | uint16 | float32 (empty: from the file name)
  std::string endian = "little";  // raw: little | big
  std::string sceneFile;          // for error messages
};

// Readers. Each throws InputError naming `path` and the offending field.
RawGrid readRaw(const std::string& path, ivec3 dims, VoxelType type, bool bigEndian);
RawGrid readRawAuto(
    const VolumeSource& src);               // dims/type from src or the `name_WxHxD_type.raw` name
RawGrid readDat(const std::string& path);   // Voreen .dat header and its raw file
RawGrid readNrrd(const std::string& path);  // .nrrd (attached) or .nhdr (detached); raw or gzip
RawGrid readVdb(const std::string& path, const std::string& gridName);  // level sets -> fog

// Writers, used by tests and `volshadow export`. They write to a temporary name and rename.
void writeRaw(const std::string& path, const RawGrid& grid, bool bigEndian = false);
void writeDat(const std::string& datPath, const RawGrid& grid);  // writes <stem>.raw beside it
void writeNrrd(const std::string& path, const RawGrid& grid, bool gzip);
void writeVdb(const std::string& path, const RawGrid& grid, const std::string& gridName);

// Loads by format ("auto" picks by extension), checks finiteness and dims.
RawGrid loadRawGrid(const VolumeSource& src);

// Maps data to intensity: clamp((v - lo) / (hi - lo), 0, 1).
Volume applyWindow(const RawGrid& grid, glm::dvec2 window);
// Default window: the type's range for integers, [min, max] of the data for float.
glm::dvec2 defaultWindow(const RawGrid& grid);

}  // namespace vs
