// Cropping the volume to its content (reference/volume/volume_crop.h, the plan's volume_crop
// stage): a small blob in a large box, from a raw file and from a VDB, renders every output byte
// the same with render.leave_out on (cropped) and off (the whole grid), while the dense volume
// shrinks; a crop one voxel too small changes pixels, so the identity can fail.
#include <algorithm>
#include <filesystem>
#include <string>

#include "frame/render_plan.h"
#include "test_util.h"
#include "volume/fog_cloud.h"

namespace vs::test {
namespace {
namespace fs = std::filesystem;

// A large box and a small blob off its centre: a hard-edged cube of intensity 1 inside a soft
// shell, so that both a sharp border and gradients meet the crop's margin.
const ivec3 kBoxDims(40, 36, 32);
const ivec3 kBlobLo(9, 12, 8), kBlobHi(18, 20, 15);  // the shell's voxels, inclusive
constexpr float kShell = 0.45f;                      // the shell's intensity; the core's is 1

float blobField(int x, int y, int z) {
  const ivec3 p(x, y, z);
  if (glm::any(glm::lessThan(p, kBlobLo)) || glm::any(glm::greaterThan(p, kBlobHi))) return 0.0f;
  const bool core = glm::all(glm::greaterThan(p, kBlobLo)) && glm::all(glm::lessThan(p, kBlobHi));
  return core ? 1.0f : kShell;
}

RawGrid blobGrid() { return makeGrid(kBoxDims, blobField); }

fs::path cropDir() {
  const fs::path dir = fs::path(VOLSHADOW_TEST_OUTPUT_DIR) / "volume_crop";
  fs::create_directories(dir);
  return dir;
}

// The blob seen obliquely (rays pass beside it through the empty box and graze the crop's
// faces), Phong-shaded under a ramp from alpha 0 at 0, with the technique named.
Scene blobScene(const std::string& technique, bool leaveOut) {
  Scene s;
  s.render.width = s.render.height = 24;
  s.render.leaveOut = leaveOut;
  s.volume.window = glm::dvec2(0.0, 1.0);
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}}, {0.4, {1, 0.8, 0.6, 0.3}}, {1.0, {1, 1, 1, 0.9}}};
  s.camera.azimuthDeg = 35.0;
  s.camera.elevationDeg = 25.0;
  s.technique.name = technique;
  return s;
}

Scene fileScene(const std::string& technique, bool leaveOut, const fs::path& file,
                const std::string& format) {
  Scene s = blobScene(technique, leaveOut);
  s.volume.source.file = file.string();
  s.volume.source.format = format;
  if (format == "raw") {
    s.volume.source.dims = kBoxDims;
    s.volume.source.type = "float32";
  }
  return s;
}

fs::path rawFile() {
  const fs::path path = cropDir() / "blob.raw";
  writeRaw(path.string(), blobGrid());
  return path;
}

fs::path vdbFile() {
  const fs::path path = cropDir() / "blob.vdb";
  writeVdb(path.string(), blobGrid(), "density");
  return path;
}

Image renderScene(const PreparedScene& p, ShadowMode mode = ShadowMode::Discrete) {
  return renderPrepared(p, mode);
}

// Every technique family: none, the opaque feeler (reads intensity against tau), the deep
// shadow map (texel rays from outside the box), the cached transmittance (a shadow volume).
const char* const kTechniques[] = {"none", "rays-opaque", "deep-shadow-map", "rays-cached"};

void expectCroppedRendersIdentical(const fs::path& file, const std::string& format) {
  for (const char* t : kTechniques) {
    const PreparedScene full = prepareScene(fileScene(t, false, file, format));
    const PreparedScene cropped = prepareScene(fileScene(t, true, file, format));
    ASSERT_FALSE(full.volume.cropped());
    ASSERT_TRUE(cropped.volume.cropped()) << cropped.crop.reason;
    EXPECT_LT(cropped.crop.storedBytes * 10, cropped.crop.fullBytes) << "a tenth of the box";
    EXPECT_TRUE(imagesIdentical(renderScene(cropped), renderScene(full),
                                "crop_" + format + "_" + std::string(t)));
  }
}

TEST(VolumeCrop, RawBlobInLargeBoxRendersEveryByteTheSameCropped) {
  expectCroppedRendersIdentical(rawFile(), "raw");
}

TEST(VolumeCrop, VdbBlobInLargeBoxRendersEveryByteTheSameCropped) {
  expectCroppedRendersIdentical(vdbFile(), "vdb");
}

TEST(VolumeCrop, ExactModeRendersEveryByteTheSameCropped) {
  const RawGrid grid = blobGrid();
  for (ShadowMode mode : {ShadowMode::ExactShadows, ShadowMode::Exact}) {
    const PreparedScene full = prepareScene(blobScene("rays", false), grid);
    const PreparedScene cropped = prepareScene(blobScene("rays", true), grid);
    ASSERT_TRUE(cropped.volume.cropped());
    EXPECT_TRUE(imagesIdentical(renderScene(cropped, mode), renderScene(full, mode),
                                std::string("crop_") + shadowModeName(mode)));
  }
}

TEST(VolumeCrop, WindowIsTheContentBoxGrownByOneVoxel) {
  VolumeCrop crop;
  const Volume v = cropToContent(blobGrid(), {0.0, 1.0}, crop);
  EXPECT_EQ(v.windowLo, kBlobLo - kCropMarginVoxels);
  EXPECT_EQ(v.windowDims, kBlobHi - kBlobLo + 1 + 2 * kCropMarginVoxels);
  EXPECT_EQ(v.dims, kBoxDims);
  // Every voxel of the whole grid reads what the uncropped volume holds.
  const Volume whole = applyWindow(blobGrid(), {0.0, 1.0});
  EXPECT_EQ(uncroppedIntensity(v), whole.intensity);
}

TEST(VolumeCrop, EmptySpaceGridsOfTheWindowMarkTheWholeGridsBlocks) {
  // The grids visit only the stored window (the footprint's clamp into it): block for block the
  // marks of the uncropped volume, for both rules. A visit that missed the window's border
  // would read the blob's voxels for the blocks outside it and mark them differently.
  const RawGrid grid = blobGrid();
  const PreparedScene full = prepareScene(blobScene("rays", false), grid);
  const PreparedScene cropped = prepareScene(blobScene("rays", true), grid);
  ASSERT_TRUE(cropped.volume.cropped());
  ASSERT_GT(cropped.skip.emptyCount(), 0u);
  EXPECT_EQ(cropped.skip.empty, full.skip.empty);
  for (const bool alphaZeroToo : {false, true}) {
    const Real tau = Real(kShell);  // the shell's intensity: blocks on both sides of tau
    EXPECT_EQ(buildBelowTauGrid(cropped.volume, cropped.table, tau, alphaZeroToo).empty,
              buildBelowTauGrid(full.volume, full.table, tau, alphaZeroToo).empty)
        << alphaZeroToo;
  }
}

TEST(VolumeCrop, VdbIsCroppedBeforeItIsDensified) {
  const RawGrid g = readVdb(vdbFile().string(), "", true);
  EXPECT_EQ(g.dims, kBoxDims);  // the box is the file's, not the content's
  EXPECT_LT(g.values.size() * 10, size_t(kBoxDims.x) * kBoxDims.y * kBoxDims.z);
  // The window holds the blob and a border of the background.
  EXPECT_TRUE(glm::all(glm::lessThan(g.windowLo, kBlobLo)));
  EXPECT_TRUE(glm::all(glm::greaterThan(g.windowLo + g.windowDims - 1, kBlobHi)));
}

TEST(VolumeCrop, CropOneVoxelTooSmallChangesPixels) {
  const RawGrid grid = blobGrid();
  const PreparedScene full = prepareScene(blobScene("rays-opaque", false), grid);
  PreparedScene tight = prepareScene(blobScene("rays-opaque", true), grid);
  tight.volume = cropToContent(grid, tight.window, tight.crop, kCropMarginVoxels - 1);
  tight.skip = buildEmptySpaceGrid(tight.volume, tight.table);
  EXPECT_FALSE(imagesIdentical(renderScene(tight), renderScene(full), "crop_too_small"));
}

TEST(VolumeCrop, PlanReportsDenseMemoryBeforeAndAfter) {
  const RawGrid grid = blobGrid();
  const RenderPlan on = makeRenderPlan(prepareScene(blobScene("none", true), grid), Backend::Cpu,
                                       ShadowMode::Discrete);
  const PlanStage* crop = on.stage("volume_crop");
  ASSERT_NE(crop, nullptr);
  EXPECT_TRUE(crop->runs);
  const uint64_t before = crop->detail["dense_bytes_uncropped"].get<uint64_t>();
  const uint64_t after = crop->detail["dense_bytes"].get<uint64_t>();
  EXPECT_EQ(before, uint64_t(kBoxDims.x) * kBoxDims.y * kBoxDims.z * sizeof(float));
  EXPECT_LT(after * 10, before);
  EXPECT_EQ(on.stage("volume")->memoryBytes, after);
  const RenderPlan off = makeRenderPlan(prepareScene(blobScene("none", false), grid), Backend::Cpu,
                                        ShadowMode::Discrete);
  EXPECT_FALSE(off.stage("volume_crop")->runs);
  EXPECT_EQ(off.stage("volume_crop")->reason, "render.leave_out is false");
  EXPECT_EQ(off.stage("volume")->memoryBytes, before);
}

// The measured table's fog (tools/leave-out-table, `volshadow fog-vdb`): sparse, the same on
// every run, densified as its corner alone, and rendered the same cropped.
TEST(VolumeCrop, FogVdbIsDensifiedAsItsCornerCloudAndRendersTheSame) {
  const ivec3 dims(64);
  const RawGrid fog = makeFogCloud(dims);
  EXPECT_EQ(fog.values, makeFogCloud(dims).values);
  const size_t active = size_t(
      std::count_if(fog.values.begin(), fog.values.end(), [](float v) { return v != 0.0f; }));
  EXPECT_GT(active, 0u);
  EXPECT_LT(active * 32, fog.values.size());
  const fs::path path = cropDir() / "fog.vdb";
  writeVdb(path.string(), fog, "density");
  EXPECT_LT(readVdb(path.string(), "", true).values.size() * 8, fog.values.size());
  Scene on = fileScene("rays", true, path, "vdb"), off = fileScene("rays", false, path, "vdb");
  on.render.width = on.render.height = off.render.width = off.render.height = 16;
  EXPECT_TRUE(
      imagesIdentical(renderScene(prepareScene(on)), renderScene(prepareScene(off)), "crop_fog"));
}

TEST(VolumeCrop, ContentOnEveryFaceIsNotCropped) {
  const RawGrid grid = makeGrid(ivec3(6, 5, 4), [](int x, int y, int z) {
    return (x == 0 && y == 0 && z == 0) || (x == 5 && y == 4 && z == 3) ? 1.0f : 0.0f;
  });
  VolumeCrop crop;
  const Volume v = cropToContent(grid, {0.0, 1.0}, crop);
  EXPECT_FALSE(crop.applied);
  EXPECT_FALSE(v.cropped());
  EXPECT_EQ(v.intensity, applyWindow(grid, {0.0, 1.0}).intensity);
}

TEST(VolumeCrop, VolumeWithoutContentKeepsOneVoxel) {
  const RawGrid grid = makeGrid(ivec3(6, 5, 4), [](int, int, int) { return 0.0f; });
  VolumeCrop crop;
  const Volume v = cropToContent(grid, {0.0, 1.0}, crop);
  EXPECT_EQ(v.windowDims, ivec3(1));
  EXPECT_EQ(uncroppedIntensity(v), applyWindow(grid, {0.0, 1.0}).intensity);
}

}  // namespace
}  // namespace vs::test
