// @brief A scalar volume on a regular grid, its world placement, and the loaders for it.
//
// Index space: voxel (i,j,k) has its centre at texture coordinate ((i,j,k) + 0.5) / dims, as a GL
// 3D texture does. World space: the volume's box is centred on the origin with extent
// dims * spacing (world units, typically mm). `intensity` holds the windowed data in [0,1], the
// value the transfer function and the shadow threshold see.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "kernels/real.h"

namespace vs {

// Voxel storage types of raw-like files.
enum class VoxelType { UInt8, UInt16, Float32 };
const char* voxelTypeName(VoxelType t);
std::optional<VoxelType> parseVoxelType(const std::string& name);  // "uint8", "uint16", "float32"
size_t voxelTypeBytes(VoxelType t);

// Data as a file holds it, before windowing: values converted to float, x fastest. A loader
// that crops (a VDB's content, reference/volume/volume_crop.h) stores only the window `windowLo` ..
// `windowLo + windowDims - 1` of the `dims` grid; every voxel outside it holds `outside`.
struct RawGrid {
  ivec3 dims{0};            // the whole grid: the world box
  glm::dvec3 spacing{1.0};  // world units per voxel, from the file if it says, else 1
  bool spacingFromFile = false;
  VoxelType type = VoxelType::Float32;
  std::vector<float> values;  // the stored window's voxels
  ivec3 windowLo{0};
  ivec3 windowDims{0};   // 0: the whole grid is stored
  float outside = 0.0f;  // the value of every voxel outside the window (a raw file's 0)
  ivec3 storedDims() const { return windowDims == ivec3(0) ? dims : windowDims; }
};

// The windowed volume the renderer samples. It stores the window `windowLo` ..
// `windowLo + windowDims - 1` of its `dims` grid (the whole grid unless cropped,
// reference/volume/volume_crop.h); a crop keeps a border of the value outside it on every face inside
// the box, so a voxel index clamped into the window reads what the whole grid holds there.
struct Volume {
  ivec3 dims{0};  // the whole grid: the world box and the texel coordinates
  glm::dvec3 spacing{1.0};
  ivec3 windowLo{0};
  ivec3 windowDims{0};
  std::vector<float> intensity;  // the window's voxels, x fastest, in [0,1]

  // Voxel (x, y, z) of the whole grid, 0 <= x < dims.x, ...
  float at(int x, int y, int z) const {
    const ivec3 w = glm::clamp(ivec3(x, y, z), windowLo, windowLo + windowDims - 1) - windowLo;
    return intensity[size_t(w.x) +
                     size_t(windowDims.x) * (size_t(w.y) + size_t(windowDims.y) * size_t(w.z))];
  }
  size_t voxelCount() const { return size_t(dims.x) * size_t(dims.y) * size_t(dims.z); }
  size_t storedVoxelCount() const {
    return size_t(windowDims.x) * size_t(windowDims.y) * size_t(windowDims.z);
  }
  bool cropped() const { return windowDims != dims; }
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
  // Loaders that can store only the data's content window do (a VDB: reference/volume/volume_crop.h);
  // set from render.leave_out by prepareScene.
  bool cropToContent = false;
};

// Readers. Each throws InputError naming `path` and the offending field.
RawGrid readRaw(const std::string& path, ivec3 dims, VoxelType type, bool bigEndian);
RawGrid readRawAuto(
    const VolumeSource& src);               // dims/type from src or the `name_WxHxD_type.raw` name
RawGrid readDat(const std::string& path);   // Voreen .dat header and its raw file
RawGrid readNrrd(const std::string& path);  // .nrrd (attached) or .nhdr (detached); raw or gzip
// Level sets -> fog. With `crop`, only the box of the grid's leaf nodes and non-background tiles
// (grown by reference/volume/volume_crop.h's margin) is densified, the rest is the background.
RawGrid readVdb(const std::string& path, const std::string& gridName, bool crop = false);

// Writers, used by tests and `volshadow export`. They write to a temporary name and rename.
void writeRaw(const std::string& path, const RawGrid& grid, bool bigEndian = false);
void writeDat(const std::string& datPath, const RawGrid& grid);  // writes <stem>.raw beside it
void writeNrrd(const std::string& path, const RawGrid& grid, bool gzip);
void writeVdb(const std::string& path, const RawGrid& grid, const std::string& gridName);

// Loads by format ("auto" picks by extension), checks finiteness and dims.
RawGrid loadRawGrid(const VolumeSource& src);

// Maps data to intensity: clamp((v - lo) / (hi - lo), 0, 1). The volume stores the grid's
// window (the whole grid unless a loader cropped it).
Volume applyWindow(const RawGrid& grid, glm::dvec2 window);
// Throws InputError (volume.window) unless lo < hi, both finite.
void checkWindow(glm::dvec2 window);
// The window's map of one value, as applyWindow maps each voxel. Double arithmetic keeps a
// [0,65535] window exact on uint16 data.
struct IntensityWindow {
  double lo, scale;
  explicit IntensityWindow(glm::dvec2 window) : lo(window.x), scale(1.0 / (window.y - window.x)) {}
  float operator()(float v) const { return float(std::clamp((double(v) - lo) * scale, 0.0, 1.0)); }
};
// Default window: the type's range for integers, [min, max] of the data for float.
glm::dvec2 defaultWindow(const RawGrid& grid);

}  // namespace vs
