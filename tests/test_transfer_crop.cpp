// Cropping the volume to the cells its transfer function (and a technique's tau) can see
// (reference/volume/volume_crop.h, cropToSeen): a box full of faint data the transfer function maps
// to alpha 0, around a visible blob, renders every output byte the same with render.leave_out on
// and off although the content crop alone keeps the whole box; a crop without its margin, or
// one that forgets tau, changes pixels, so the identity can fail.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "frame/render_plan.h"
#include "test_util.h"

namespace vs::test {
namespace {

const ivec3 kBoxDims(40, 36, 32);
const ivec3 kBlobLo(12, 12, 10), kBlobHi(21, 20, 17);  // the blob's voxels, inclusive
// The faint field fills the rest of the box with values in [kFaint, 2 kFaint): alpha 0 under
// the transfer function below, which sees only from kSeenFrom on.
constexpr float kFaint = 0.1f;
constexpr double kSeenFrom = 0.3;
constexpr float kShell = 0.45f;  // the blob's outer layer; its core is 1
// The tau scene's slab between the blob and the light (which shines from +y): invisible
// (alpha 0 below kSlabSeenFrom) but at least tau = 0.5, so the opaque feelers stop in it.
constexpr float kSlab = 0.55f;
constexpr double kSlabSeenFrom = 0.6;
constexpr int kSlabLoY = 26, kSlabHiY = 28;

// A deterministic value in [0, 1) per voxel, so the faint field is not constant.
float hash01(int x, int y, int z) {
  const uint32_t h = uint32_t(x) * 73856093u ^ uint32_t(y) * 19349663u ^ uint32_t(z) * 83492791u;
  return float(h % 1000u) / 1000.0f;
}

bool inBox(ivec3 p, ivec3 lo, ivec3 hi) {
  return glm::all(glm::greaterThanEqual(p, lo)) && glm::all(glm::lessThanEqual(p, hi));
}

float blob(ivec3 p) {
  if (!inBox(p, kBlobLo, kBlobHi)) return 0.0f;
  return inBox(p, kBlobLo + 1, kBlobHi - 1) ? 1.0f : kShell;
}

RawGrid faintGrid() {
  return makeGrid(kBoxDims, [](int x, int y, int z) {
    const float b = blob(ivec3(x, y, z));
    return b > 0.0f ? b : kFaint * (1.0f + hash01(x, y, z));
  });
}

RawGrid slabGrid() {
  return makeGrid(kBoxDims, [](int x, int y, int z) {
    const float b = blob(ivec3(x, y, z));
    if (b > 0.0f) return b;
    if (y >= kSlabLoY && y <= kSlabHiY) return kSlab;
    return kFaint * (1.0f + hash01(x, y, z));
  });
}

// The blob seen obliquely and Phong-shaded (so gradients meet the crop's margin), under a
// transfer function that sees nothing below `seenFrom`.
Scene faintScene(const std::string& technique, bool leaveOut, double seenFrom = kSeenFrom) {
  Scene s;
  s.render.width = s.render.height = 24;
  s.render.leaveOut = leaveOut;
  s.volume.window = glm::dvec2(0.0, 1.0);
  s.transfer.keys = {{0.0, {1, 1, 1, 0.0}},
                     {seenFrom, {1, 1, 1, 0.0}},
                     {seenFrom + 0.1, {1, 0.8, 0.6, 0.3}},
                     {1.0, {1, 1, 1, 0.9}}};
  s.camera.azimuthDeg = 35.0;
  s.camera.elevationDeg = 25.0;
  s.technique.name = technique;
  return s;
}

// Every family: none, the opaque feeler (tau), the shadow map (tau, texel rays), the deep shadow
// map, the cached transmittance (a shadow volume).
const char* const kTechniques[] = {"none", "rays-opaque", "shadow-map", "deep-shadow-map",
                                   "rays-cached"};

TEST(TransferCrop, FaintDataTheTransferFunctionCannotSeeIsCroppedAndEveryByteIsTheSame) {
  const RawGrid grid = faintGrid();
  for (const char* t : kTechniques) {
    const PreparedScene full = prepareScene(faintScene(t, false), grid);
    const PreparedScene cropped = prepareScene(faintScene(t, true), grid);
    // The faint field reaches every face: the content crop alone keeps the whole box.
    ASSERT_EQ(cropped.crop.contentWindow.dims, kBoxDims);
    ASSERT_TRUE(cropped.crop.transferApplied) << cropped.crop.transferReason;
    EXPECT_LT(cropped.crop.storedBytes * 4, cropped.crop.fullBytes) << t;
    EXPECT_TRUE(imagesIdentical(renderPrepared(cropped), renderPrepared(full),
                                "transfer_crop_" + std::string(t)));
  }
}

TEST(TransferCrop, ExactModesRenderEveryByteTheSameCropped) {
  const RawGrid grid = faintGrid();
  for (const char* t : {"rays", "rays-opaque"})
    for (ShadowMode mode : {ShadowMode::ExactShadows, ShadowMode::Exact}) {
      const PreparedScene full = prepareScene(faintScene(t, false), grid);
      const PreparedScene cropped = prepareScene(faintScene(t, true), grid);
      ASSERT_TRUE(cropped.crop.transferApplied);
      EXPECT_TRUE(imagesIdentical(renderPrepared(cropped, mode), renderPrepared(full, mode),
                                  std::string("transfer_crop_") + t + "_" + shadowModeName(mode)));
    }
}

// Data that the transfer function cannot see but the opaque feelers stop in (at least tau)
// stays: rendered the same, and a crop that forgets tau loses the slab's shadow on the blob.
TEST(TransferCrop, DataAtOrAboveTauIsKeptForTheTechniquesThatTestIt) {
  const RawGrid grid = slabGrid();
  const PreparedScene full = prepareScene(faintScene("rays-opaque", false, kSlabSeenFrom), grid);
  const PreparedScene cropped = prepareScene(faintScene("rays-opaque", true, kSlabSeenFrom), grid);
  ASSERT_TRUE(cropped.crop.transferApplied) << cropped.crop.transferReason;
  EXPECT_TRUE(imagesIdentical(renderPrepared(cropped), renderPrepared(full), "transfer_crop_tau"));
  // The slab is inside the window.
  EXPECT_GT(cropped.volume.windowLo.y + cropped.volume.windowDims.y - 1, kSlabHiY);

  PreparedScene noTau = prepareScene(faintScene("rays-opaque", true, kSlabSeenFrom), grid);
  VolumeCrop crop;
  const Volume content = cropToContent(grid, noTau.window, crop);
  noTau.volume = cropToSeen(content, 0.0f, SeenRule{&noTau.table, std::nullopt}, crop);
  noTau.crop = VolumeCrop{};  // the crop records no assumption: render it as it is
  noTau.skip = buildEmptySpaceGrid(noTau.volume, noTau.table);
  EXPECT_FALSE(
      imagesIdentical(renderPrepared(noTau), renderPrepared(full), "transfer_crop_no_tau"));
}

TEST(TransferCrop, ACropWithoutItsMarginChangesPixels) {
  const RawGrid grid = faintGrid();
  const PreparedScene full = prepareScene(faintScene("none", false), grid);
  PreparedScene tight = prepareScene(faintScene("none", true), grid);
  VolumeCrop crop;
  const Volume content = cropToContent(grid, tight.window, crop);
  tight.volume =
      cropToSeen(content, 0.0f, SeenRule{&tight.table, std::nullopt}, crop, kCropMarginVoxels - 1);
  tight.crop = VolumeCrop{};
  tight.skip = buildEmptySpaceGrid(tight.volume, tight.table);
  EXPECT_FALSE(imagesIdentical(renderPrepared(tight), renderPrepared(full), "transfer_crop_tight"));
}

TEST(TransferCrop, LeftOutWithItsReasonForPreintegrationAndSharedVolumes) {
  const RawGrid grid = faintGrid();
  Scene pre = faintScene("none", true);
  pre.transfer.preintegrated = true;
  const PreparedScene p = prepareScene(pre, grid);
  EXPECT_FALSE(p.crop.transferApplied);
  EXPECT_NE(p.crop.transferReason.find("pre-integrated"), std::string::npos);
  const PreparedScene shared = prepareScene(faintScene("none", true), grid, CropTo::Content);
  EXPECT_FALSE(shared.crop.transferApplied);
  EXPECT_NE(shared.crop.transferReason.find("serves other techniques"), std::string::npos);
  EXPECT_EQ(shared.volume.windowDims, kBoxDims);
}

// A volume cropped for one scene refuses a scene that would see more of it.
TEST(TransferCrop, RenderingAnotherScenesTauOrClassificationOnTheCropIsRefused) {
  const RawGrid grid = faintGrid();
  PreparedScene p = prepareScene(faintScene("rays-cached", true), grid);
  ASSERT_TRUE(p.crop.transferApplied);
  p.scene.technique.name = "rays-opaque";  // tests tau, which the crop did not keep cells for
  EXPECT_THROW(renderPrepared(p), std::logic_error);
  p.scene.technique.name = "rays-cached";
  p.scene.transfer.preintegrated = true;
  p.preint = buildPreintegratedTable(p.table.entries, 0.5);
  EXPECT_THROW(renderPrepared(p), std::logic_error);
  PreparedScene q = prepareScene(faintScene("rays-opaque", true), grid);
  q.scene.technique.tau = 0.9;  // a larger tau sees fewer cells: still exact
  EXPECT_NO_THROW(renderPrepared(q));
}

TEST(TransferCrop, PlanReportsTheContentAndTheSeenWindow) {
  const RenderPlan plan = makeRenderPlan(prepareScene(faintScene("none", true), faintGrid()),
                                         Backend::Cpu, ShadowMode::Discrete);
  const PlanStage* crop = plan.stage("volume_crop");
  ASSERT_NE(crop, nullptr);
  EXPECT_TRUE(crop->runs);
  EXPECT_TRUE(crop->detail["transfer_crop"].get<bool>());
  EXPECT_LT(crop->detail["dense_bytes"].get<uint64_t>() * 4,
            crop->detail["dense_bytes_content"].get<uint64_t>());
  EXPECT_EQ(plan.stage("volume")->memoryBytes, crop->detail["dense_bytes"].get<uint64_t>());
}

}  // namespace
}  // namespace vs::test
