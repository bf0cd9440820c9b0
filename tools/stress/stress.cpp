// The stress suite's runner: every case x technique x mode, the studies that relate several
// renders (monotonicity, convergence order, far light), cost against mild neighbours, and the
// table and JSON they print.
#include "stress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "base/clock.h"
#include "base/error.h"
#include "stress_cases.h"
#include "techniques/technique_table.h"

namespace vs::stress {
namespace {

using nlohmann::json;

// A case may cost this many times its mild neighbour (times its expected scale) before it
// fails; the time floor keeps millisecond noise of tiny renders out of the ratio.
constexpr double kCostSlack = 10;
constexpr double kTimeFloorMs = 50;
// Expected order of the feeler and primary Riemann sums (right / left endpoint rules): 1. A
// fitted slope above this says the error shrinks as it should; 0 would be no convergence.
constexpr double kMinOrder = 0.7;
// Far point light: mean |colour difference| to the directional light may be this plus
// kFarSlope * R / d (R the bounding radius): the light directions differ by at most R / d.
constexpr double kFarNoise = 1e-5;
constexpr double kFarSlope = 1;
// Deep shadow maps hold S within +-epsilon of the feeler transmittance; two of them may then
// disagree with monotonicity by twice that.
constexpr double kMonotoneSlack = 1e-6;
constexpr double kFloatMin = 1.2e-38;  // FLT_MIN: the discrete S underflows to 0 below it

struct BudgetExceeded : std::runtime_error {
  BudgetExceeded() : std::runtime_error("over the run budget") {}
};

// Renders with a deadline checked after every tile and shadow-volume slice.
Image renderWithBudget(const PreparedScene& p, ShadowMode mode, const Options& o, RenderStats& st) {
  RenderOptions opt;
  opt.threads = o.threads;
  opt.mode = mode;
  const auto deadline = Clock::now() + std::chrono::microseconds(int64_t(o.runBudgetMs * 1e3));
  auto guard = [deadline](size_t, size_t) {
    if (Clock::now() > deadline) throw BudgetExceeded();
  };
  opt.progress = guard;
  opt.shadowProgress = guard;
  return renderFrame(p, opt, st);
}

Check makeCheck(const std::string& name, double value, double limit, const std::string& detail) {
  return Check{name, value <= limit, value, limit, detail};
}

bool isDeep(const std::string& t) { return findTechnique(t)->map == MapData::DeepShadowMap; }

Row runCase(const Case& c, const std::string& technique, const ModeSpec& mode, const Options& o) {
  Row row{c.name, technique, mode.name, {}, 0, 0, ""};
  auto t0 = Clock::now();
  try {
    PreparedScene p = prepareScene(caseScene(c, technique), c.grid);
    RenderStats st;
    Image img = renderWithBudget(p, mode.mode, o, st);
    row.ms = msSince(t0);
    row.steps = st.samplesEvaluated + st.samplesSkipped;
    row.checks = checkFrame(img, modelBounds(p));
    if (c.expectVisible) {
      size_t seen = 0;
      const int iOp = img.channelIndex("opacity");
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) seen += img.at(x, y, iOp) > 0;
      row.checks.push_back(makeCheck("nothing visible", seen == 0 ? 1 : 0, 0,
                                     "1 when no pixel has opacity > 0 (the volume must show)"));
    }
    if (c.closedForm)
      for (Check& k : c.closedForm(p, img, mode.mode, o.perturb)) row.checks.push_back(k);
  } catch (const BudgetExceeded&) {
    row.ms = msSince(t0);
    row.checks.push_back(Check{"run budget", false, row.ms, o.runBudgetMs, "ms, stopped"});
  } catch (const InputError& e) {
    row.ms = msSince(t0);
    const std::string what = e.what();
    const bool documented = !c.mapsReject.empty() && what.find(c.mapsReject) != std::string::npos;
    if (documented)
      row.checks.push_back(Check{"rejected with a clear error", true, 0, 0, what});
    else
      row.error = what;
  } catch (const std::exception& e) {
    row.ms = msSince(t0);
    row.error = std::string("internal error: ") + e.what();
  }
  return row;
}

// Cost: steps (deterministic) and, where timing counts, time against the mild neighbour.
void addCostChecks(std::vector<Row>& rows, const std::vector<Case>& cases, const Options& o) {
  std::map<std::string, const Row*> byKey;
  for (const Row& r : rows) byKey[r.caseName + "|" + r.technique + "|" + r.mode] = &r;
  std::map<std::string, const Case*> caseByName;
  for (const Case& c : cases) caseByName[c.name] = &c;
  for (Row& r : rows) {
    auto ci = caseByName.find(r.caseName);
    if (ci == caseByName.end() || ci->second->mild.empty()) continue;
    auto mi = byKey.find(ci->second->mild + "|" + r.technique + "|" + r.mode);
    if (mi == byKey.end() || !mi->second->error.empty() || mi->second->steps == 0) continue;
    const Row& m = *mi->second;
    const double allowed = kCostSlack * ci->second->costScale;
    if (r.steps > 0)
      r.checks.push_back(makeCheck("cost: steps", double(r.steps) / double(m.steps), allowed,
                                   "steps / mild neighbour's (" + m.caseName + ")"));
    if (o.timeIsCost)
      r.checks.push_back(makeCheck("cost: time", r.ms / (m.ms + kTimeFloorMs), allowed,
                                   "ms / (mild neighbour's + 50)"));
  }
}

// --- Studies: invariants over several renders ---

PreparedScene studyScene(json doc, const RawGrid& grid, const std::string& technique) {
  json params = doc.value("technique", json::object());
  json t = {{"name", technique}};
  for (auto it = params.begin(); it != params.end(); ++it)
    if (techniqueTakes(technique, it.key())) t[it.key()] = *it;
  doc["technique"] = t;
  // The probes read S where no primary sample may (in empty blocks): every stage runs, so a
  // sparse shadow volume builds every cell.
  doc["render"]["leave_out"] = false;
  return prepareScene(parseScene(doc, "stress:study"), grid);
}

// S at each probe point, through the technique's own lookup (cached, map or feeler).
std::vector<double> probeShadow(const PreparedScene& p, ShadowMode mode,
                                const std::vector<glm::dvec3>& probes) {
  RaycastSetup setup = makeRaycastSetup(p);
  auto state = buildShadowState(p, setup, mode);
  std::vector<double> out;
  withShadowFunction(
      *state, setup,
      [&](auto shadowFn) {
        for (const auto& q : probes) out.push_back(double(shadowFn(vec3(q), nullptr)));
      },
      p.scene.render.exactError);
  return out;
}

json studyBase(double alphaAtOne) {
  return {{"volume", {{"builtin", "synthetic"}, {"window", {0.0, 1.0}}}},
          {"transfer_function",
           {{"keys", json::array({{0.0, 1, 1, 1, 0.0}, {1.0, 1, 1, 1, alphaAtOne}})}}},
          {"light", {{"direction", {0.2, 1.0, 0.1}}}},
          {"render", {{"width", 8}, {"height", 8}, {"termination_opacity", 1.0}, {"tile_size", 2}}},
          {"technique", {{"resolution", 64}}}};
}

// S must not grow when absorption (alpha) or the occluding slab's thickness grows.
Row studyMonotone(const std::string& what, const std::string& technique, const ModeSpec& mode) {
  Row row{"study:S-monotone-in-" + what, technique, mode.name, {}, 0, 0, ""};
  auto t0 = Clock::now();
  const int n = 8;
  const std::vector<glm::dvec3> probes = {{0, -3.25, 0}, {1.5, -2.5, -1}, {-2, -3.75, 2}};
  std::vector<std::vector<double>> series;
  try {
    if (what == "absorption") {
      const RawGrid g = constantGrid(ivec3(n), 1.0f);
      for (double a : {1e-6, 1e-3, 0.1, 0.5, 0.9, 1 - 1e-6, 1.0})
        series.push_back(probeShadow(studyScene(studyBase(a), g, technique), mode.mode, probes));
    } else {
      for (int k = 0; k <= n - 2; ++k) {
        RawGrid g = constantGrid(ivec3(n), 0.0f);
        for (int z = 0; z < n; ++z)
          for (int y = n - k; y < n; ++y)
            for (int x = 0; x < n; ++x) g.values[size_t(x) + n * (size_t(y) + size_t(n) * z)] = 1;
        series.push_back(probeShadow(studyScene(studyBase(0.3), g, technique), mode.mode, probes));
      }
    }
  } catch (const std::exception& e) {
    row.error = e.what();
    return row;
  }
  double worstRise = 0;
  for (size_t i = 1; i < series.size(); ++i)
    for (size_t j = 0; j < probes.size(); ++j) {
      double rise = series[i][j] - series[i - 1][j];
      worstRise = std::isnan(rise) ? INFINITY : std::max(worstRise, rise);
    }
  // Exact shadows are within the requested error of the truth each: two may disagree by twice.
  const double slack = mode.mode != ShadowMode::Discrete ? 2 * RenderDesc{}.exactError
                       : isDeep(technique)               ? 2 * TechniqueDesc{}.epsilon
                                                         : kMonotoneSlack;
  row.checks.push_back(
      makeCheck("S non-increasing", worstRise, slack, "largest rise of S as " + what + " grows"));
  row.ms = msSince(t0);
  row.steps = series.size() * probes.size();
  return row;
}

// Least-squares slope of log(error) against log(step).
double fittedOrder(const std::vector<double>& steps, const std::vector<double>& errors) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double m = double(steps.size());
  for (size_t i = 0; i < steps.size(); ++i) {
    double x = std::log(steps[i]), y = std::log(std::max(errors[i], 1e-300));
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  return (m * sxy - sx * sy) / (m * sxx - sx * sx);
}

std::string seriesText(const std::vector<double>& steps, const std::vector<double>& errors) {
  std::ostringstream os;
  for (size_t i = 0; i < steps.size(); ++i) os << (i ? ", " : "") << steps[i] << ": " << errors[i];
  return os.str();
}

Check orderCheck(const std::string& name, const std::vector<double>& steps,
                 const std::vector<double>& errors) {
  const double order = fittedOrder(steps, errors);
  Check c{name, order >= kMinOrder && errors.back() < errors.front(), order, kMinOrder,
          "fitted order (expected 1); error by step " + seriesText(steps, errors)};
  if (!std::isfinite(order)) c.pass = false;
  return c;
}

// Feelers -> the exact transmittance as the feeler step (and offset) shrink: the feeler
// product is a right-endpoint Riemann sum of the optical depth, first order.
Row studyFeelerConvergence(const Options& o) {
  Row row{"study:feeler-convergence", "rays", "discrete -> exact shadow", {}, 0, 0, ""};
  auto t0 = Clock::now();
  const int n = 16;
  const RawGrid g = smoothBallGrid(n);
  const std::vector<glm::dvec3> probes = {{0, -6, 0}, {2, -4.5, 1}, {-3, -5, -2}, {1, 0, 0}};
  const std::vector<double> steps = o.quick ? std::vector<double>{1, 0.5, 0.25}
                                            : std::vector<double>{1, 0.5, 0.25, 0.125, 0.0625};
  try {
    std::vector<double> exact = probeShadow(studyScene(studyBase(0.5), g, "rays"),
                                            ShadowMode::Exact, probes),
                        errors;
    for (double h : steps) {
      json doc = studyBase(0.5);
      doc["technique"]["feeler_step"] = h;
      doc["technique"]["offset"] = h;
      std::vector<double> s = probeShadow(studyScene(doc, g, "rays"), ShadowMode::Discrete, probes);
      double e = 0;
      for (size_t j = 0; j < probes.size(); ++j) e = std::max(e, std::abs(s[j] - exact[j]));
      errors.push_back(e);
    }
    row.checks.push_back(orderCheck("feeler convergence order", steps, errors));
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.ms = msSince(t0);
  return row;
}

// The discrete march -> the exact integral as render.step shrinks (left-endpoint sum with
// sample-and-hold colour, first order), technique none so only the primary ray differs.
Row studyPrimaryConvergence(const Options& o) {
  Row row{"study:primary-convergence", "none", "discrete -> exact", {}, 0, 0, ""};
  auto t0 = Clock::now();
  const RawGrid g = smoothBallGrid(16);
  const std::vector<double> steps = o.quick ? std::vector<double>{1, 0.5, 0.25}
                                            : std::vector<double>{1, 0.5, 0.25, 0.125, 0.0625};
  try {
    RenderStats st;
    Image exact = renderWithBudget(studyScene(studyBase(0.5), g, "none"), ShadowMode::Exact, o, st);
    std::vector<double> errors;
    for (double h : steps) {
      json doc = studyBase(0.5);
      doc["render"]["step"] = h;
      Image d = renderWithBudget(studyScene(doc, g, "none"), ShadowMode::Discrete, o, st);
      row.steps += st.samplesEvaluated + st.samplesSkipped;
      double e = 0;
      for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x)
          for (int c = 0; c < 4; ++c)
            e = std::max(e, double(std::abs(d.at(x, y, c) - exact.at(x, y, c))));
      errors.push_back(e);
    }
    row.checks.push_back(orderCheck("primary convergence order", steps, errors));
  } catch (const BudgetExceeded&) {
    row.checks.push_back(Check{"run budget", false, msSince(t0), o.runBudgetMs, "ms, stopped"});
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.ms = msSince(t0);
  return row;
}

// A point light d away along the directional light's direction renders as that light, up to
// the angle R / d the two subtend at the volume.
Row studyFarLight(const std::string& technique, const ModeSpec& mode, const Options& o) {
  Row row{"study:far-point-light", technique, mode.name, {}, 0, 0, ""};
  auto t0 = Clock::now();
  Case c;
  for (Case& k : buildCases())
    if (k.name == "shadow-defaults") c = std::move(k);
  const glm::dvec3 dir = glm::normalize(glm::dvec3(0.3, 1.0, 0.2));
  const double radius = 0.5 * glm::length(glm::dvec3(c.grid.dims) * c.grid.spacing);
  const std::vector<double> distances = o.quick
                                            ? std::vector<double>{1e6, 1e20}
                                            : std::vector<double>{1e4, 1e6, 1e9, 1e12, 1e20, 1e30};
  try {
    RenderStats st;
    Image ref = renderWithBudget(prepareScene(caseScene(c, technique), c.grid), mode.mode, o, st);
    double worstRatio = 0;
    std::ostringstream detail;
    detail << "mean |colour - directional| by distance:";
    for (double d : distances) {
      Case k = c;
      k.scene["light"] = {{"type", "point"},
                          {"position", json::array({d * dir.x, d * dir.y, d * dir.z})}};
      Image img = renderWithBudget(prepareScene(caseScene(k, technique), k.grid), mode.mode, o, st);
      double sum = 0;
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
          for (int ch = 0; ch < 3; ++ch)
            sum += std::abs(double(img.at(x, y, ch)) - ref.at(x, y, ch));
      const double mean = sum / (3.0 * img.width * img.height);
      // Exact shadows and colours carry their requested error on both sides.
      const double exactNoise = mode.mode != ShadowMode::Discrete ? 2 * RenderDesc{}.exactError : 0;
      const double allowed = kFarNoise + exactNoise + kFarSlope * radius / d;
      worstRatio = std::isnan(mean) ? INFINITY : std::max(worstRatio, mean / allowed);
      detail << " " << d << ": " << mean;
    }
    row.checks.push_back(makeCheck("far point light -> directional", worstRatio, 1.0,
                                   detail.str() + " (value: worst difference / allowed)"));
  } catch (const BudgetExceeded&) {
    row.checks.push_back(Check{"run budget", false, msSince(t0), o.runBudgetMs, "ms, stopped"});
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.ms = msSince(t0);
  return row;
}

// In a homogeneous slab the light path's transmittance has a closed form: exp(-sigma len)
// exactly (exact mode, within its tolerance of tol * len), and (1 - a)^(n h / dt_ref) for n
// feeler samples h apart starting h out (discrete, within float rounding of n factors).
Row studySlabShadow(double alpha, const ModeSpec& mode, const Options& o) {
  char name[64];
  std::snprintf(name, sizeof name, "study:slab-shadow-closed-form-a=%g", alpha);
  Row row{name, "rays", mode.name, {}, 0, 0, ""};
  auto t0 = Clock::now();
  const int n = 8;
  const RawGrid g = constantGrid(ivec3(n), 1.0f);
  const std::vector<glm::dvec3> probes = {{0, -3.25, 0}, {1.5, -2.5, -1}, {-2, 0.3, 2}};
  json doc = studyBase(alpha);
  doc["transfer_function"]["keys"][0][4] = alpha;  // constant alpha
  const double h = 0.25;
  doc["technique"]["feeler_step"] = h;
  doc["technique"]["offset"] = h;
  try {
    PreparedScene p = studyScene(doc, g, "rays");
    std::vector<double> s = probeShadow(p, mode.mode, probes);
    const double a = double(p.table.entries.front().a);
    const glm::dvec3 L = glm::normalize(glm::dvec3(0.2, 1.0, 0.1));
    const double sigma = a >= 1 ? INFINITY : -std::log1p(-a);
    double worst = 0, tolMax = 0;
    for (size_t j = 0; j < probes.size(); ++j) {
      // Exit distance of the light path from the box [-n/2, n/2]^3.
      double len = INFINITY;
      for (int ax = 0; ax < 3; ++ax)
        if (L[ax] != 0)
          len = std::min(len, ((L[ax] > 0 ? 0.5 * n : -0.5 * n) - probes[j][ax]) / L[ax]);
      double expected, tol;
      if (mode.mode == ShadowMode::Discrete) {
        const int k = int(std::floor((len - h) / h + 1e-4)) + 1;
        expected = a >= 1 ? 0.0 : std::exp(-sigma * k * h);
        // Per factor: log2 and exp2 of x = r log2(1 - a) in float, each within an ulp, move
        // the factor by (3 + 2 ln2 |x|) ulp at most, and the product rounds once; twice that
        // for margin. Below FLT_MIN float keeps no relative accuracy.
        const double x = std::abs(h * std::log2(1 - a));
        tol = expected * k * 2 * (4 + 2 * std::log(2.0) * x) * 0x1p-24 + kFloatMin;
      } else {
        expected = a >= 1 ? 0.0 : std::exp(-sigma * len);
        // The requested absolute error on S, and one float rounding of the returned S.
        tol = p.scene.render.exactError + expected * 0x1p-23 + 1e-300;
      }
      expected *= 1 + o.perturb;
      const double e = std::abs(s[j] - expected);
      worst = std::isnan(e) ? INFINITY : std::max(worst, e / tol);
      tolMax = std::max(tolMax, tol);
    }
    row.checks.push_back(
        makeCheck("slab shadow closed form", worst, 1.0, "worst |S - closed form| / tolerance"));
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.ms = msSince(t0);
  row.steps = probes.size();
  return row;
}

const ModeSpec* findMode(const std::string& name) {
  for (const ModeSpec& m : suiteModes())
    if (m.name == name) return &m;
  return nullptr;
}

// Discrete -> exact-shadows images (the same primary march, feelers against exact shadows) as
// the feeler step and offset halve; runs where the build has an exact-shadows mode.
Row studyImageFeelerConvergence(const ModeSpec& exactShadows, const Options& o) {
  Row row{
      "study:image-feeler-convergence", "rays", "discrete -> " + exactShadows.name, {}, 0, 0, ""};
  auto t0 = Clock::now();
  const RawGrid g = smoothBallGrid(16);
  const std::vector<double> steps = o.quick ? std::vector<double>{1, 0.5, 0.25}
                                            : std::vector<double>{1, 0.5, 0.25, 0.125, 0.0625};
  try {
    RenderStats st;
    Image ref = renderWithBudget(studyScene(studyBase(0.5), g, "rays"), exactShadows.mode, o, st);
    std::vector<double> errors;
    for (double h : steps) {
      json doc = studyBase(0.5);
      doc["technique"]["feeler_step"] = h;
      doc["technique"]["offset"] = h;
      Image d = renderWithBudget(studyScene(doc, g, "rays"), ShadowMode::Discrete, o, st);
      row.steps += st.samplesEvaluated + st.samplesSkipped;
      double e = 0;
      for (int y = 0; y < d.height; ++y)
        for (int x = 0; x < d.width; ++x)
          for (int c = 0; c < 3; ++c)
            e = std::max(e, double(std::abs(d.at(x, y, c) - ref.at(x, y, c))));
      errors.push_back(e);
    }
    row.checks.push_back(orderCheck("image feeler convergence order", steps, errors));
  } catch (const BudgetExceeded&) {
    row.checks.push_back(Check{"run budget", false, msSince(t0), o.runBudgetMs, "ms, stopped"});
  } catch (const std::exception& e) {
    row.error = e.what();
  }
  row.ms = msSince(t0);
  return row;
}

std::vector<Row> runStudies(const Options& o, const std::function<void(const Row&)>& emit) {
  std::vector<Row> rows;
  auto add = [&](Row r) {
    if (emit) emit(r);
    rows.push_back(std::move(r));
  };
  auto wanted = [&](const std::string& name) {
    return o.only.empty() || name.find(o.only) != std::string::npos;
  };
  if (wanted("study:S-monotone"))
    for (const char* what : {"absorption", "thickness"})
      for (const auto& t : knownTechniques())
        for (const auto& m : suiteModes()) add(studyMonotone(what, t, m));
  if (wanted("study:feeler-convergence")) add(studyFeelerConvergence(o));
  if (wanted("study:primary-convergence")) add(studyPrimaryConvergence(o));
  if (const ModeSpec* es = findMode("exact-shadows"))
    if (wanted("study:image-feeler-convergence")) add(studyImageFeelerConvergence(*es, o));
  if (wanted("study:slab-shadow"))
    for (double a : {0.5, 1 - 1e-6, 1e-7})
      for (const auto& m : suiteModes()) add(studySlabShadow(a, m, o));
  if (wanted("study:far-point-light"))
    for (const auto& t : knownTechniques())
      for (const auto& m : suiteModes()) {
        // Exact shadows come in three kinds (none, opaque, transmittance): run those.
        if (m.mode != ShadowMode::Discrete && t != "none" && t != "rays-opaque" && t != "rays")
          continue;
        if (o.quick && m.mode != ShadowMode::Discrete) continue;
        add(studyFarLight(t, m, o));
      }
  return rows;
}

std::string fmtValue(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

}  // namespace

const std::vector<ModeSpec>& suiteModes() {
  static const std::vector<ModeSpec> modes = {{"discrete", ShadowMode::Discrete},
                                              {"exact-shadows", ShadowMode::ExactShadows},
                                              {"exact", ShadowMode::Exact}};
  return modes;
}

bool Row::pass() const {
  if (!error.empty()) return false;
  for (const Check& c : checks)
    if (!c.pass) return false;
  return true;
}

const Check* Row::headline() const {
  const Check* best = nullptr;
  double bestRatio = -1;
  for (const Check& c : checks) {
    if (!c.pass) return &c;
    double ratio = c.limit > 0 ? c.value / c.limit : 0;
    if (ratio >= bestRatio) bestRatio = ratio, best = &c;  // ties: the later, more specific check
  }
  return best;
}

size_t Report::failures() const {
  return size_t(std::count_if(rows.begin(), rows.end(), [](const Row& r) { return !r.pass(); }));
}

Report runStress(const Options& o, const std::function<void(const Row&)>& onRow) {
  auto t0 = Clock::now();
  Report report;
  const std::vector<Case> all = buildCases();
  std::vector<Case> cases;
  for (const Case& c : all)
    if ((!o.quick || c.quick) && (o.only.empty() || c.name.find(o.only) != std::string::npos))
      cases.push_back(c);
  // Mild neighbours run too, so cost has a reference.
  for (const Case& c : all)
    if (std::any_of(cases.begin(), cases.end(), [&](const Case& k) { return k.mild == c.name; }) &&
        std::none_of(cases.begin(), cases.end(), [&](const Case& k) { return k.name == c.name; }))
      cases.insert(cases.begin(), c);
  for (const Case& c : cases)
    for (const auto& t : knownTechniques())
      for (const auto& m : suiteModes()) report.rows.push_back(runCase(c, t, m, o));
  addCostChecks(report.rows, cases, o);
  if (onRow)
    for (const Row& r : report.rows) onRow(r);
  for (Row& r : runStudies(o, onRow)) report.rows.push_back(std::move(r));
  if (report.rows.empty())
    throw InputError("<command line>", "--only", "no case or study matches '" + o.only + "'");
  report.totalMs = msSince(t0);
  return report;
}

std::string formatTable(const Report& report) {
  std::ostringstream os;
  os << "| case | technique | mode | result | check: value (limit) | ms | steps |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (const Row& r : report.rows) {
    std::string what;
    if (!r.error.empty()) {
      what = "error: " + r.error;
    } else if (const Check* c = r.headline()) {
      what = c->invariant + ": " + fmtValue(c->value) + " (" + fmtValue(c->limit) + ")";
    }
    os << "| " << r.caseName << " | " << r.technique << " | " << r.mode << " | "
       << (r.pass() ? "pass" : "FAIL") << " | " << what << " | " << fmtValue(r.ms) << " | "
       << r.steps << " |\n";
  }
  return os.str();
}

std::string formatSummary(const Report& report) {
  struct Agg {
    int runs = 0, passed = 0;
    double maxMs = 0;
    uint64_t maxSteps = 0;
    std::map<std::string, int> failing;  // invariant -> runs failing it
  };
  std::vector<std::string> order;
  std::map<std::string, Agg> agg;
  for (const Row& r : report.rows) {
    std::string key = r.caseName + " | " + r.mode;
    if (!agg.count(key)) order.push_back(key);
    Agg& a = agg[key];
    ++a.runs;
    a.passed += r.pass();
    a.maxMs = std::max(a.maxMs, r.ms);
    a.maxSteps = std::max(a.maxSteps, r.steps);
    if (!r.error.empty()) ++a.failing["error"];
    for (const Check& c : r.checks)
      if (!c.pass) ++a.failing[c.invariant];
  }
  std::ostringstream os;
  os << "| case | mode | passed | failing invariants (runs) | max ms | max steps |\n"
     << "|---|---|---|---|---|---|\n";
  for (const auto& key : order) {
    const Agg& a = agg[key];
    std::string failing;
    for (const auto& [name, n] : a.failing)
      failing += (failing.empty() ? "" : ", ") + name + " (" + std::to_string(n) + ")";
    os << "| " << key << " | " << a.passed << "/" << a.runs << " | " << failing << " | "
       << fmtValue(a.maxMs) << " | " << a.maxSteps << " |\n";
  }
  os << "\n"
     << report.rows.size() - report.failures() << " of " << report.rows.size() << " runs pass; "
     << fmtValue(report.totalMs / 1000) << " s\n";
  return os.str();
}

json reportJson(const Report& report) {
  json rows = json::array();
  for (const Row& r : report.rows) {
    json checks = json::array();
    for (const Check& c : r.checks)
      checks.push_back({{"invariant", c.invariant},
                        {"pass", c.pass},
                        {"value", std::isfinite(c.value) ? json(c.value) : json(fmtValue(c.value))},
                        {"limit", c.limit},
                        {"detail", c.detail}});
    json row = {
        {"case", r.caseName}, {"technique", r.technique}, {"mode", r.mode},  {"pass", r.pass()},
        {"ms", r.ms},         {"steps", r.steps},         {"checks", checks}};
    if (!r.error.empty()) row["error"] = r.error;
    rows.push_back(row);
  }
  return {{"runs", report.rows.size()},
          {"failures", report.failures()},
          {"total_ms", report.totalMs},
          {"rows", rows}};
}

}  // namespace vs::stress
