// Pre-integrated classification: the table's entries against closed forms and an independent
// quadrature, a slab through a linear ramp against its closed form (and a wrong opacity
// correction caught), convergence to the exact integral with the post-classified march,
// empty-space skipping exact under it, and its input errors.
#include <cmath>
#include <cstdio>

#include "frame/render_plan.h"
#include "test_util.h"
#include "volume/preintegrated_table.h"

namespace vs::test {
namespace {

const ivec3 kSlabDims{16, 16, 16};
constexpr int kTableSize = 256;

// G(a) = (1 - a) ln(1 - a) + a: integral_0^a -ln(1 - x) dx, written here independently of the
// table code.
double rampDepth(double a) { return (1.0 - a) * std::log(1.0 - a) + a; }

// Optical depth (reference steps) of a column whose intensity goes linearly from v0 at the
// first texel centre to v1 at the last through the alpha ramp a(s) = A s, the clamped half
// voxel at either end included: D = (tau(v0) + tau(v1)) / 2 + 15 / (v1 - v0) integral tau ds.
double columnDepth(double A, double v0, double v1) {
  const double cells = double(kSlabDims.z - 1);
  return 0.5 * (-std::log(1.0 - A * v0)) + 0.5 * (-std::log(1.0 - A * v1)) +
         cells / (v1 - v0) * (rampDepth(A * v1) - rampDepth(A * v0)) / A;
}

// A white transfer function with alpha a(s) = A s, pre-integrated, sampled at half a voxel so
// the clamp's kinks at the first and last texel centre fall on samples: every segment sees a
// linear field.
Scene rampScene(double A) {
  Scene s = headOnScene(0.0);
  s.transfer.keys = {{0.0, {1, 1, 1, 0}}, {1.0, {1, 1, 1, A}}};
  s.transfer.tableSize = kTableSize;
  s.transfer.preintegrated = true;
  s.render.stepVoxels = 0.5;
  return s;
}

RawGrid zRamp(double v0, double v1) {
  return makeGrid(kSlabDims, [=](int, int, int z) {
    return float(v0 + (v1 - v0) * double(z) / double(kSlabDims.z - 1));
  });
}

double centre(const Image& img, const char* channel) {
  return img.at(img.width / 2, img.height / 2, img.channelIndex(channel));
}

TEST(PreintegratedTable, ConstantSegmentIsThePostClassifiedSample) {
  std::vector<glm::vec4> table = {{0.2f, 0.4f, 0.8f, 0.3f}, {1, 1, 1, 0.9f}};
  for (double r : {0.25, 0.5, 2.0}) {
    glm::dvec4 e = preintegrateSegment(table, 0, 0, r);
    const double alpha = 1.0 - std::pow(1.0 - double(table[0].a), r);
    EXPECT_NEAR(e.a, alpha, 1e-15);
    EXPECT_NEAR(e.b, double(table[0].b) * alpha, 1e-15);
  }
}

TEST(PreintegratedTable, OpacityOfARampSegmentIsTheClosedForm) {
  // One 1D cell from alpha 0.1 to 0.95: alpha = 1 - exp(-r (G(a1) - G(a0)) / (a1 - a0)).
  std::vector<glm::vec4> table = {{1, 1, 1, 0.1f}, {1, 1, 1, 0.95f}};
  const double a0 = double(table[0].a), a1 = double(table[1].a);
  for (double r : {0.5, 1.0, 3.0}) {
    const double expected = 1.0 - std::exp(-r * (rampDepth(a1) - rampDepth(a0)) / (a1 - a0));
    EXPECT_NEAR(preintegrateSegment(table, 0, 1, r).a, expected, 1e-14) << r;
    EXPECT_NEAR(preintegrateSegment(table, 1, 0, r).a, expected, 1e-14) << r;
  }
  // Alpha reaching 1 at one end has a finite depth: G(1) = 1.
  std::vector<glm::vec4> opaqueEnd = {{1, 1, 1, 0}, {1, 1, 1, 1}};
  EXPECT_NEAR(preintegrateSegment(opaqueEnd, 0, 1, 1.0).a, 1.0 - std::exp(-1.0), 1e-14);
}

// C = integral_0^1 c(x) tau(x) r exp(-r integral_0^x tau) dx by the midpoint rule on a fine
// grid: the independent oracle of the colour weighting.
double colourByQuadrature(double c0, double c1, double a0, double a1, double r) {
  constexpr int kSteps = 200000;
  double depth = 0, colour = 0;
  for (int k = 0; k < kSteps; ++k) {
    const double x = (k + 0.5) / kSteps;
    const double tau = -std::log(1.0 - (a0 + x * (a1 - a0))) * r / kSteps;
    colour += (c0 + x * (c1 - c0)) * std::exp(-depth - 0.5 * tau) * tau;
    depth += tau;
  }
  return colour;
}

TEST(PreintegratedTable, ColourIsWeightedByTheAttenuationWithinTheSegment) {
  // Red falls from 1 to 0 while alpha rises: the front's colour dominates, by how much only
  // the attenuation inside the segment decides.
  std::vector<glm::vec4> table = {{1, 0, 0, 0.2f}, {0, 0, 0, 0.9f}};
  const double r = 2.0;
  const glm::dvec4 e = preintegrateSegment(table, 0, 1, r);
  const double expected = colourByQuadrature(1, 0, table[0].a, table[1].a, r);
  // The stated bound: alpha |dc| / (2 K).
  const double bound = e.a * 1.0 / (2.0 * kPreintSubCells);
  EXPECT_NEAR(e.r, expected, bound);
  // Well inside it (second order on this smooth cell), where a colour taken without the
  // attenuation, mean(c) alpha, is not.
  EXPECT_NEAR(e.r, expected, 0.1 * bound);
  EXPECT_GT(std::abs(0.5 * e.a - expected), 0.1 * bound);
}

TEST(PreintegrationClosedForm, SlabThroughALinearRampOnTheTableGrid) {
  // Texel values on every other entry of the table, so samples (texel centres and midpoints)
  // read entries: the result is the closed form up to float rounding.
  const double A = 0.6, v0 = 40.0 / 255.0, v1 = (40.0 + 2 * 15 * 6) / 255.0;
  Image img = render(rampScene(A), zRamp(v0, v1));
  const double expected = 1.0 - std::exp(-columnDepth(A, v0, v1));
  EXPECT_NEAR(centre(img, "opacity"), expected, 2e-6);
  EXPECT_NEAR(centre(img, "R"), expected, 2e-6);  // white: premultiplied colour = opacity
}

TEST(PreintegrationClosedForm, SlabThroughALinearRampOffTheGrid) {
  // Arbitrary texel values: bilinear lookups between entries, each within the change of an
  // entry over one table cell (second order for this smooth integrand: below 1e-5 a segment).
  const double A = 0.8, v0 = 0.137, v1 = 0.911;
  Image img = render(rampScene(A), zRamp(v0, v1));
  const double expected = 1.0 - std::exp(-columnDepth(A, v0, v1));
  EXPECT_NEAR(centre(img, "opacity"), expected, 1e-4);
}

TEST(PreintegrationClosedForm, ATableNotScaledForTheSegmentLengthFailsTheSlab) {
  // The wrong correction: the table built for a segment of one reference step while the
  // march takes half steps (alpha not scaled for the segment length). A thin ramp, so the
  // slab is far from opaque either way.
  const double A = 0.1, v0 = 40.0 / 255.0, v1 = (40.0 + 2 * 15 * 6) / 255.0;
  Scene s = rampScene(A);
  PreparedScene p = prepareScene(s, zRamp(v0, v1));
  p.preint = buildPreintegratedTable(p.table.entries, 1.0);
  p.preint.stepRatio = s.render.stepVoxels / s.render.referenceStepVoxels;  // as if right
  const double expected = 1.0 - std::exp(-columnDepth(A, v0, v1));
  EXPECT_GT(std::abs(centre(renderPrepared(p), "opacity") - expected), 1e-2);
}

TEST(PreintegrationClosedForm, EmptySpaceSkippingChangesNoPixel) {
  // A band of material between empty space: segments that leave an empty block still count.
  RawGrid g = makeGrid({32, 32, 32}, [](int x, int y, int z) {
    glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / 32.0 - 0.5;
    return float(std::exp(-glm::dot(p, p) / 0.02));
  });
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, 0}},
                     {0.45, {1, 1, 1, 0}},
                     {0.5, {1, 0.2, 0.1, 0.8}},
                     {0.55, {1, 1, 1, 0}},
                     {1.0, {0.2, 0.4, 1, 0.3}}};
  s.transfer.preintegrated = true;
  s.render.width = s.render.height = 24;
  s.volume.window = glm::dvec2(0, 1);
  s.render.emptySpaceSkipping = true;
  RenderStats st;
  Image skipped = renderPrepared(prepareScene(s, g), ShadowMode::Discrete, 0, &st);
  s.render.emptySpaceSkipping = false;
  EXPECT_TRUE(imagesIdentical(render(s, g), skipped, "preint_skip"));
}

// Over R, G, B of every pixel; the images may have different channel counts.
double meanAbsRgb(const Image& a, const Image& b) {
  const size_t pixels = a.pixels.size() / a.channels.size();
  double sum = 0;
  for (size_t i = 0; i < pixels; ++i)
    for (size_t c = 0; c < 3; ++c)
      sum += std::abs(a.pixels[i * a.channels.size() + c] - b.pixels[i * b.channels.size() + c]);
  return sum / double(pixels * 3);
}

TEST(PreintegrationConvergence, BothClassificationsConvergeToTheExactIntegral) {
  // A sharp band (the kind pre-integration is for) on a smooth blob; the exact mode integrates
  // the continuous field, which both marches approximate.
  RawGrid g = makeGrid({24, 24, 24}, [](int x, int y, int z) {
    glm::dvec3 p = (glm::dvec3(x, y, z) + 0.5) / 24.0 - 0.5;
    return float(std::exp(-glm::dot(p, p) / 0.06));
  });
  Scene s;
  s.transfer.keys = {{0.0, {0.9, 0.6, 0.3, 0.0}},
                     {0.6, {0.9, 0.6, 0.3, 0.05}},
                     {0.62, {1.0, 0.1, 0.6, 0.9}},
                     {0.64, {0.3, 0.6, 0.9, 0.05}},
                     {1.0, {0.3, 0.6, 0.9, 0.1}}};
  s.render.width = s.render.height = 16;
  s.render.terminationOpacity = 1.0;
  s.volume.window = glm::dvec2(0, 1);
  PreparedScene pe = prepareScene(s, g);
  RenderOptions opt;
  opt.mode = ShadowMode::Exact;
  RenderStats st;
  const Image exact = renderFrame(pe, opt, st);
  std::vector<double> post, pre;
  for (double step : {1.0, 0.25, 0.0625}) {
    s.render.stepVoxels = step;
    s.transfer.preintegrated = false;
    post.push_back(meanAbsRgb(render(s, g), exact));
    s.transfer.preintegrated = true;
    pre.push_back(meanAbsRgb(render(s, g), exact));
  }
  for (size_t k = 1; k < pre.size(); ++k) {
    EXPECT_LT(pre[k], 0.5 * pre[k - 1]) << k;
    EXPECT_LT(post[k], 0.75 * post[k - 1]) << k;
  }
  // At the coarse step the band is what the post-classified march misses.
  EXPECT_LT(pre.front(), 0.5 * post.front());
  EXPECT_LT(pre.back(), 2e-3);
}

TEST(PreintegrationPlan, TheTableIsAStageOfTheDiscreteMarchOnly) {
  Scene s = rampScene(0.5);
  PreparedScene p = prepareScene(s, zRamp(0.1, 0.9));
  const RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  const PlanStage* st = plan.stage("preintegrated_table");
  ASSERT_NE(st, nullptr);
  EXPECT_TRUE(st->runs);
  EXPECT_EQ(st->memoryBytes, uint64_t(kTableSize) * kTableSize * sizeof(glm::vec4));
  EXPECT_FALSE(
      makeRenderPlan(p, Backend::Cpu, ShadowMode::Exact).stage("preintegrated_table")->runs);
  s.transfer.preintegrated = false;
  EXPECT_FALSE(makeRenderPlan(prepareScene(s, zRamp(0.1, 0.9)), Backend::Cpu, ShadowMode::Discrete)
                   .stage("preintegrated_table")
                   ->runs);
}

TEST(PreintegrationInput, ATableTooLargeToPreintegrateNamesTheField) {
  const std::string out = outputDir("preintegration") + "/never.exr";
  std::remove(out.c_str());
  CliRun r = runCli(
      "render builtin:synthetic --set transfer_function.preintegrated=true --set "
      "transfer_function.table_size=4096 -o " +
      out);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.output.find("transfer_function.table_size"), std::string::npos) << r.output;
  FILE* written = std::fopen(out.c_str(), "rb");
  EXPECT_EQ(written, nullptr) << "an output was written";
  if (written) std::fclose(written);
}

}  // namespace
}  // namespace vs::test
