// An OpenVDB level set is converted to a fog volume on load (the loader's one conversion that
// the round-trip tests do not reach, since volshadow writes fog volumes).
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

#include "base/error.h"
#include "test_util.h"

namespace vs::test {
namespace {

TEST(VdbLevelSet, LevelSetLoadsAsFogVolume) {
  openvdb::initialize();
  const float radius = 10.0f, voxel = 1.0f;
  auto sphere = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
      radius, openvdb::Vec3f(0, 0, 0), voxel, 3.0f);
  sphere->setName("surface");
  ASSERT_EQ(sphere->getGridClass(), openvdb::GRID_LEVEL_SET);
  std::string path = outputDir("vdb_level_set") + "/sphere.vdb";
  openvdb::io::File(path).write({sphere});

  VolumeSource src;
  src.file = path;
  src.grid = "surface";
  RawGrid g = loadRawGrid(src);
  // The fog volume covers the interior: about the sphere's diameter in voxels on each axis.
  for (int a = 0; a < 3; ++a) {
    EXPECT_GE(g.dims[a], 2 * int(radius) - 1);
    EXPECT_LE(g.dims[a], 2 * int(radius) + 3);
  }
  auto [lo, hi] = std::minmax_element(g.values.begin(), g.values.end());
  EXPECT_GE(*lo, 0.0f);
  EXPECT_LE(*hi, 1.0f);
  const ivec3 c = g.dims / 2;
  EXPECT_FLOAT_EQ(g.values[size_t(c.x) + size_t(g.dims.x) * (size_t(c.y) + size_t(g.dims.y) * c.z)],
                  1.0f);         // deep inside: fully dense
  EXPECT_LT(g.values[0], 0.5f);  // the bounding box's corner lies outside the sphere
  EXPECT_TRUE(g.spacingFromFile);
  EXPECT_DOUBLE_EQ(g.spacing.x, voxel);

  src.grid = "density";
  EXPECT_THROW(loadRawGrid(src), InputError);
}

}  // namespace
}  // namespace vs::test
