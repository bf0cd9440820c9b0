// OpenVDB reader and writer. The OpenVDB headers stay in this file: they are slow to compile.
#include <fmt/format.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/LevelSetUtil.h>

#include <climits>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <system_error>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/memory_limit.h"
#include "volume/volume.h"
#include "volume/volume_crop.h"

namespace vs {
namespace fs = std::filesystem;

namespace {

// Written by writeVdb so that a round trip keeps the box even where border voxels are 0 (and so
// inactive, which would shrink the active bounding box).
constexpr const char* kDimsMeta = "volshadow_dims";
constexpr const char* kOriginMeta = "volshadow_origin";

void initOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

openvdb::FloatGrid::Ptr selectGrid(openvdb::io::File& file, const std::string& path,
                                   const std::string& gridName) {
  const openvdb::GridPtrVecPtr metas = file.readAllGridMetadata();
  std::string available;
  for (const auto& g : *metas)
    available +=
        (available.empty() ? "" : ", ") + ("'" + g->getName() + "' (" + g->valueType() + ")");
  if (available.empty()) available = "none";

  if (!gridName.empty()) {
    for (const auto& g : *metas) {
      if (g->getName() != gridName) continue;
      if (!g->isType<openvdb::FloatGrid>())
        throw InputError(
            path, "volume.grid",
            "grid '" + gridName + "' holds " + g->valueType() + "; only float grids are supported");
      return openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(gridName));
    }
    throw InputError(path, "volume.grid",
                     "no grid named '" + gridName + "'; available: " + available);
  }
  for (const auto& g : *metas)
    if (g->isType<openvdb::FloatGrid>())
      return openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid(g->getName()));
  throw InputError(path, "volume.grid", "the file has no float grid; available: " + available);
}

// The box of everything that may differ from the background: every leaf node (its inactive
// voxels may hold any value) and every tile whose value is not the background or that is
// active. Empty when the tree holds only the background.
openvdb::CoordBBox nonBackgroundBox(const openvdb::FloatGrid& grid) {
  const openvdb::FloatTree& tree = grid.tree();
  openvdb::CoordBBox box;  // empty
  for (auto leaf = tree.cbeginLeaf(); leaf; ++leaf) box.expand(leaf->getNodeBoundingBox());
  auto tile = tree.cbeginValueAll();
  tile.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);  // tiles, not voxels
  for (; tile; ++tile)
    if (tile.isValueOn() || tile.getValue() != tree.background()) box.expand(tile.getBoundingBox());
  return box;
}

// The part of `box` to densify: the non-background box grown by the crop margin, within `box`;
// the voxel at box.min() when there is none.
openvdb::CoordBBox croppedBox(const openvdb::FloatGrid& grid, const openvdb::CoordBBox& box) {
  openvdb::CoordBBox content = nonBackgroundBox(grid);
  if (!content.empty()) {
    content.expand(kCropMarginVoxels);
    content.intersect(box);
  }
  return content.empty() ? openvdb::CoordBBox(box.min(), box.min()) : content;
}

RawGrid readVdbImpl(const std::string& path, const std::string& gridName, bool crop) {
  openvdb::io::File file(path);
  file.open(false);  // no delayed loading: the whole grid is copied to dense anyway
  openvdb::FloatGrid::Ptr grid = selectGrid(file, path, gridName);
  file.close();
  if (!grid) throw InputError(path, "volume.grid", "cannot read the grid as a float grid");
  const std::string name = grid->getName();

  if (grid->getGridClass() == openvdb::GRID_LEVEL_SET) {
    grid = grid->deepCopy();
    openvdb::tools::sdfToFogVolume(*grid);
  }

  openvdb::CoordBBox box;
  const auto dimsMeta = grid->getMetadata<openvdb::Vec3IMetadata>(kDimsMeta);
  const auto originMeta = grid->getMetadata<openvdb::Vec3IMetadata>(kOriginMeta);
  if (dimsMeta && originMeta) {
    const openvdb::Vec3i d = dimsMeta->value(), o = originMeta->value();
    checkDims(ivec3(d.x(), d.y(), d.z()), path, kDimsMeta);
    // 64-bit so that bogus metadata cannot overflow the box corner.
    for (int a = 0; a < 3; ++a)
      if (int64_t(o[a]) + d[a] - 1 > INT32_MAX)
        throw InputError(path, kOriginMeta, "origin plus dims overflows the index space");
    box = openvdb::CoordBBox(openvdb::Coord(o), openvdb::Coord(o + d - openvdb::Vec3i(1)));
  } else {
    if (grid->activeVoxelCount() == 0)
      throw InputError(path, "volume.grid", "grid '" + name + "' has no active voxels");
    box = grid->evalActiveVoxelBoundingBox();
    const openvdb::Coord d = box.dim();
    checkDims(ivec3(d.x(), d.y(), d.z()), path, "volume.grid");
  }

  RawGrid out;
  const openvdb::Coord d = box.dim();
  out.dims = ivec3(d.x(), d.y(), d.z());
  // Only the window is densified; every voxel outside it is the background.
  const openvdb::CoordBBox window = crop ? croppedBox(*grid, box) : box;
  const openvdb::Coord wd = window.dim(), wlo = window.min() - box.min();
  checkVolumeMemory(ivec3(wd.x(), wd.y(), wd.z()), path, dimsMeta ? kDimsMeta : "volume.grid");
  if (window != box) {
    out.windowLo = ivec3(wlo.x(), wlo.y(), wlo.z());
    out.windowDims = ivec3(wd.x(), wd.y(), wd.z());
    out.outside = grid->background();
  }
  out.type = VoxelType::Float32;
  out.values.resize(size_t(wd.x()) * size_t(wd.y()) * size_t(wd.z()));
  openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(window, out.values.data());
  openvdb::tools::copyToDense(*grid, dense);

  const openvdb::Vec3d vs = grid->transform().voxelSize();
  out.spacing = glm::dvec3(vs.x(), vs.y(), vs.z());
  out.spacingFromFile = true;
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(out.spacing[a]) || !(out.spacing[a] > 0.0))
      throw InputError(path, "transform",
                       fmt::format("voxel size {}x{}x{} is not positive", vs.x(), vs.y(), vs.z()));
  return out;
}

}  // namespace

RawGrid readVdb(const std::string& path, const std::string& gridName, bool crop) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, "volume.file", "file not found");
  initOpenVdb();
  try {
    return readVdbImpl(path, gridName, crop);
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    // OpenVDB throws its own exceptions, or bad_alloc when a corrupt header asks for huge buffers.
    throw InputError(path, "volume.file", std::string("OpenVDB: ") + e.what());
  }
}

void writeVdb(const std::string& path, const RawGrid& grid, const std::string& gridName) {
  checkDims(grid.dims, path, "dims");
  const size_t voxels = size_t(grid.dims.x) * size_t(grid.dims.y) * size_t(grid.dims.z);
  if (grid.values.size() != voxels)
    throw InputError(path, "dims",
                     fmt::format("{} values do not fill dims {}x{}x{}", grid.values.size(),
                                 grid.dims.x, grid.dims.y, grid.dims.z));
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(grid.spacing[a]) || !(grid.spacing[a] > 0.0))
      throw InputError(path, "spacing", "spacing must be positive and finite");
  initOpenVdb();
  AtomicFile file(path);
  try {
    auto vdb = openvdb::FloatGrid::create(0.0f);
    const glm::dvec3 s = grid.spacing;
    if (s.x == s.y && s.y == s.z) {
      vdb->setTransform(openvdb::math::Transform::createLinearTransform(s.x));
    } else {
      openvdb::Mat4R m = openvdb::Mat4R::identity();
      m.preScale(openvdb::Vec3d(s.x, s.y, s.z));
      vdb->setTransform(openvdb::math::Transform::createLinearTransform(m));
    }
    vdb->setName(gridName.empty() ? std::string("density") : gridName);
    vdb->setGridClass(openvdb::GRID_FOG_VOLUME);
    vdb->insertMeta(kDimsMeta,
                    openvdb::Vec3IMetadata(openvdb::Vec3i(grid.dims.x, grid.dims.y, grid.dims.z)));
    vdb->insertMeta(kOriginMeta, openvdb::Vec3IMetadata(openvdb::Vec3i(0, 0, 0)));

    auto acc = vdb->getAccessor();
    size_t i = 0;
    for (int z = 0; z < grid.dims.z; ++z)
      for (int y = 0; y < grid.dims.y; ++y)
        for (int x = 0; x < grid.dims.x; ++x, ++i)
          if (grid.values[i] != 0.0f) acc.setValueOn(openvdb::Coord(x, y, z), grid.values[i]);

    openvdb::io::File out(file.tempPath());
    out.write(openvdb::GridPtrVec{vdb});
    out.close();
  } catch (const openvdb::Exception& e) {
    throw InputError(path, "output", std::string("OpenVDB: ") + e.what());
  }
  file.commit();
}

}  // namespace vs
