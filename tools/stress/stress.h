// @brief `volshadow stress`: the stiff and extreme suite. Small cases built in memory (edge
// opacities, degenerate geometry, lights and cameras at the edges, parameters at their limits),
// every technique in every mode on each, checked against invariants (finite channels, the
// model's colour and opacity bounds, S in [0,1], closed forms, monotonicity, convergence order,
// far point light -> directional light, cost against a mild neighbour).
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "frame/renderer.h"
#include "frame/shadow_technique.h"
#include "scene/scene.h"

namespace vs::stress {

// The modes the suite runs, as data: a mode this build gains is one more line in suiteModes().
struct ModeSpec {
  std::string name;  // as `--mode` spells it
  ShadowMode mode;
};
const std::vector<ModeSpec>& suiteModes();

// One invariant held on one run: the worst value found and the bound it is held to.
struct Check {
  std::string invariant;
  bool pass = true;
  double value = 0;
  double limit = 0;
  std::string detail;  // what the value is, when the name does not say
};

// One case x technique x mode (or one study point set).
struct Row {
  std::string caseName, technique, mode;
  std::vector<Check> checks;
  double ms = 0;       // render time (studies: all their renders)
  uint64_t steps = 0;  // primary sample positions (discrete) or accepted integration steps
  std::string error;   // what a run that threw said; a failure unless the case expects it
  bool pass() const;
  // The check the table shows: the first failing one, else the one with the largest value/limit.
  const Check* headline() const;
};

struct Options {
  bool quick = false;          // the subset the tests run (seconds)
  int threads = 0;             // 0: all hardware threads (no pixel depends on it)
  double runBudgetMs = 10000;  // one render over this is stopped and fails its cost check
  bool timeIsCost = true;      // time ratios count as cost failures (off in timed tests)
  std::string only;            // run only cases whose name contains this
  // Tests only: scales every closed-form expectation by (1 + perturb), so the suite must fail.
  double perturb = 0;
};

struct Report {
  std::vector<Row> rows;
  double totalMs = 0;
  size_t failures() const;
};

Report runStress(const Options& options, const std::function<void(const Row&)>& onRow = {});
// case x technique x mode table, then a summary per case and mode.
std::string formatTable(const Report& report);
std::string formatSummary(const Report& report);
nlohmann::json reportJson(const Report& report);

// --- Exposed for the tests ---

// What the model allows a pixel: premultiplied colour c with 0 <= c <= opacity * maxColor +
// (1 - opacity) * background (maxColor per channel: the largest transfer-function albedo times
// ambient + diffuse * radiance, plus specular * radiance, or the albedo alone unshaded), alpha
// and opacity in [0,1], S in [0,1], light_distance >= 0 exactly where depth >= 0.
struct FrameBounds {
  double maxColor[3] = {1, 1, 1};
  double background[4] = {0, 0, 0, 0};  // premultiplied, as the renderer composites it
};
FrameBounds modelBounds(const PreparedScene& prepared);
std::vector<Check> checkFrame(const Image& image, const FrameBounds& bounds);

}  // namespace vs::stress
