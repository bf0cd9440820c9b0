// The up-front memory check counts what the render plan keeps: the volume as cropped, and no
// technique data the plan leaves out. A scene over the budget is refused before any allocation
// with a message naming the estimate and the budget; the same scene fits when the plan leaves
// the large buffer out.
#include <fstream>
#include <string>

#include "base/error.h"
#include "frame/memory_budget.h"
#include "frame/render_plan.h"
#include "test_util.h"

namespace vs::test {
namespace {

// A small ball in a large box: the crop stores a few percent of it.
const ivec3 kBoxDims(48, 48, 48);
RawGrid ballInLargeBox() {
  return makeGrid(kBoxDims, [](int x, int y, int z) {
    const glm::dvec3 d = glm::dvec3(x, y, z) - glm::dvec3(10.0);
    return glm::length(d) < 4.0 ? 1.0f : 0.0f;
  });
}

Scene smallFrame(const std::string& technique) {
  Scene s = headOnScene(0.5, 8);
  s.sourceName = "budget.json";
  s.technique.name = technique;
  return s;
}

// Sets the process-wide limit for one test and restores it after.
struct LimitScope {
  uint64_t saved = memoryLimitBytes();
  explicit LimitScope(uint64_t bytes) { setMemoryLimitBytes(bytes); }
  ~LimitScope() { setMemoryLimitBytes(saved); }
};

uint64_t planEstimate(const PreparedScene& p) {
  const RenderPlan plan = makeRenderPlan(p, Backend::Cpu, ShadowMode::Discrete);
  uint64_t sum = 0;
  for (const MemoryItem& i : estimateRenderMemory(p.scene, memoryNeedsOf(plan, p))) sum += i.bytes;
  return sum;
}

// The whole volume is 48^3 floats (432 KiB); cropped it is 11^3 (5.2 KiB). A budget between the
// two estimates admits the cropped render and refuses the uncropped one, naming both figures.
TEST(PlanMemoryBudget, CroppedVolumeFitsWhereTheWholeOneIsRefused) {
  Scene on = smallFrame("none"), off = smallFrame("none");
  off.render.leaveOut = false;
  const PreparedScene cropped = prepareScene(on, ballInLargeBox());
  const PreparedScene whole = prepareScene(off, ballInLargeBox());
  const uint64_t small = planEstimate(cropped), large = planEstimate(whole);
  ASSERT_LT(small + 400 * 1024, large);
  const LimitScope limit((small + large) / 2);
  EXPECT_NO_THROW(renderPrepared(cropped));
  try {
    renderPrepared(whole);
    ADD_FAILURE() << "not refused";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "budget.json");
    EXPECT_EQ(e.field(), "volume");
    const std::string what = e.what();
    EXPECT_NE(what.find("the render needs an estimated " + formatBytes(large)), std::string::npos)
        << what;
    EXPECT_NE(what.find("over the memory limit of " + formatBytes((small + large) / 2)),
              std::string::npos)
        << what;
  }
}

// Shading off: the plan leaves the deep shadow map out, and a budget far below the map admits
// the render; with render.leave_out false the map is built and the render is refused.
TEST(PlanMemoryBudget, TechniqueDataThePlanLeavesOutIsNotCounted) {
  Scene on = smallFrame("deep-shadow-map");
  on.technique.mapResolution = 1024;  // 1024^2 x (8 layers x 8 B + 2 B) = 66 MiB
  Scene off = on;
  off.render.leaveOut = false;
  const PreparedScene leftOut = prepareScene(on, ballInLargeBox());
  const PreparedScene built = prepareScene(off, ballInLargeBox());
  const LimitScope limit(uint64_t(8) << 20);
  EXPECT_LT(planEstimate(leftOut), uint64_t(1) << 20);
  EXPECT_NO_THROW(renderPrepared(leftOut));
  try {
    renderPrepared(built);
    ADD_FAILURE() << "not refused";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "technique.layers");
    EXPECT_NE(std::string(e.what()).find("deep shadow map of 1024^2 texels"), std::string::npos)
        << e.what();
  }
}

// The CLI refuses it with exit code 1 (tools/cli/exit_codes.h) and the message, before rendering:
// a 16^3 raw volume whose 2048^2 deep shadow map (264 MiB) is left out with shading off.
TEST(PlanMemoryBudget, CliRefusesOverBudgetWithExitCodeOne) {
  const std::string dir = outputDir("plan_memory");
  writeRaw(dir + "/ball_16x16x16_float32.raw", makeGrid(ivec3(16), [](int x, int y, int z) {
             return glm::length(glm::dvec3(x, y, z) - glm::dvec3(7.5)) < 5.0 ? 1.0f : 0.0f;
           }));
  {
    std::ofstream f(dir + "/ball.json");
    f << R"({"volume": {"file": "ball_16x16x16_float32.raw"},
             "technique": {"name": "deep-shadow-map", "resolution": 2048},
             "shading": {"enabled": false}, "render": {"width": 8, "height": 8}})";
  }
  const std::string args = "render " + dir + "/ball.json --memory-limit 64M -o " + dir + "/x.exr";
  const CliRun fits = runCli(args);
  EXPECT_EQ(fits.exitCode, 0) << fits.output;
  const CliRun refused = runCli(args + " --set render.leave_out=false");
  EXPECT_EQ(refused.exitCode, 1) << refused.output;
  EXPECT_NE(refused.output.find("technique.layers: the render needs an estimated"),
            std::string::npos)
      << refused.output;
  EXPECT_NE(refused.output.find("over the memory limit of 64.00 MiB"), std::string::npos)
      << refused.output;
}

}  // namespace
}  // namespace vs::test
