#include "sweep_plan.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <set>

#include "base/error.h"

namespace vs::sweep {
namespace {

using nlohmann::json;

const std::string kCommandLine = "<command line>";
const std::string kStep = "render.step";
// The primary march's classification: every technique takes it (it is no technique key).
const std::string kPreintegrated = "transfer_function.preintegrated";
const std::string kTechniquePrefix = "technique.";

Axis axis(const std::string& key, std::vector<std::string> values) { return {key, values}; }

// A shadow volume at 1/divisor of the volume's cells per axis (at least one cell).
std::string shadowVolumeAt(glm::ivec3 dims, int divisor) {
  auto side = [&](int n) { return std::to_string(std::max(1, (n + divisor - 1) / divisor)); };
  return "[" + side(dims.x) + "," + side(dims.y) + "," + side(dims.z) + "]";
}

bool takes(const std::string& technique, const std::string& key) {
  if (key == kStep || key == kPreintegrated) return true;
  return key.rfind(kTechniquePrefix, 0) == 0 &&
         techniqueTakes(technique, key.substr(kTechniquePrefix.size()));
}

std::vector<std::string> selectedTechniques(const Options& o) {
  if (o.technique == "all") return knownTechniques();
  const auto& known = knownTechniques();
  if (std::find(known.begin(), known.end(), o.technique) == known.end())
    throw InputError(kCommandLine, "--technique",
                     "unknown technique '" + o.technique + "' (a technique.name or all)");
  return {o.technique};
}

std::vector<Override> baseOverrides(const Options& o) {
  std::vector<Override> out;
  for (const auto& s : o.sets) out.push_back(parseOverride(s));
  if (!o.size.empty()) {
    int w = 0, h = 0;
    char x = 0, rest = 0;
    if (std::sscanf(o.size.c_str(), "%d%c%d%c", &w, &x, &h, &rest) != 3 || x != 'x' || w < 1 ||
        h < 1)
      throw InputError(kCommandLine, "--size", "expected WxH, e.g. 128x128, got '" + o.size + "'");
    out.push_back({"render.width", std::to_string(w)});
    out.push_back({"render.height", std::to_string(h)});
  }
  return out;
}

// The base overrides a technique takes (a technique key applies where the technique takes it).
std::vector<Override> overridesFor(const Options& o, const std::string& technique) {
  std::vector<Override> out;
  for (const auto& ov : baseOverrides(o)) {
    if (ov.key == "technique.name")
      throw InputError(kCommandLine, "--set technique.name", "the sweep sets it: use --technique");
    if (ov.key.rfind(kTechniquePrefix, 0) != 0 || takes(technique, ov.key)) out.push_back(ov);
  }
  out.push_back({"technique.name", "\"" + technique + "\""});
  return out;
}

// The technique rendered for a reference: any technique of the form gives the same exact image.
std::string representative(ExactForm form) {
  switch (form) {
    case ExactForm::None:
      return "none";
    case ExactForm::Opaque:
      return "rays-opaque";
    case ExactForm::Transmittance:
      return "rays";
  }
  return "none";
}

// Every form's colour reference is its exact mode, so every point's colour error is the whole
// error against what the technique approximates (shadow approximation and primary march,
// the `none` rows giving the march's share) and the points of all techniques compare on one
// front. The opaque form's exact mode is affordable since the cubic crossing search (README,
// Exact modes: `mixed` at 128^2 in 43 CPU-s). The shadow approximation alone is the S error,
// against exact-shadows.
ShadowMode colourReferenceMode(ExactForm) { return ShadowMode::Exact; }

int addReference(Plan& plan, const PreparedScene& base, const Scene& pointScene, ExactForm form,
                 ShadowMode mode) {
  ReferenceJob r;
  r.form = form;
  r.mode = mode;
  r.scene = pointScene;
  r.scene.technique = TechniqueDesc{};
  r.scene.technique.name = representative(form);
  json j = resolvedSceneJson(r.scene, base);
  json technique = {{"exact_form", exactFormName(form)}};
  if (form == ExactForm::Opaque) technique["tau"] = pointScene.technique.tau;
  j["technique"] = technique;
  j["mode"] = shadowModeName(mode);
  // Exact mode integrates the continuous ray: neither render.step nor the classification of
  // the discrete march changes a pixel of it.
  if (mode == ShadowMode::Exact) {
    j["render"].erase("step");
    j["transfer_function"].erase("preintegrated");
  }
  r.canonical = j.dump();
  r.key = hashText(r.canonical);
  for (size_t i = 0; i < plan.references.size(); ++i)
    if (plan.references[i].key == r.key) return int(i);
  plan.references.push_back(std::move(r));
  return int(plan.references.size() - 1);
}

// One point of a grid: the keys it sets apart from the scene's values (none: the base point).
struct GridPoint {
  std::string axis, value;  // the keys and values joined by kJoin, as the rows name them
  std::vector<Override> overrides;
};
const std::string kJoin = "+";

const Axis* findAxis(const std::vector<Axis>& axes, const std::string& key) {
  auto it = std::find_if(axes.begin(), axes.end(), [&](const Axis& a) { return a.key == key; });
  return it == axes.end() ? nullptr : &*it;
}

// The base point, each axis's values one at a time, then the step crossed with the
// classification (a pre-integrated march at each step, so the front shows which step each
// classification needs for an error). A crossed point equal to an earlier one (a value that is
// the scene's) has the same key and is dropped by makePlan, so it keeps the simpler name.
std::vector<GridPoint> gridOf(const std::vector<Axis>& axes) {
  std::vector<GridPoint> grid = {{}};
  for (const auto& a : axes)
    for (const auto& v : a.values) grid.push_back({a.key, v, {{a.key, v}}});
  const Axis* step = findAxis(axes, kStep);
  const Axis* classification = findAxis(axes, kPreintegrated);
  if (step && classification)
    for (const auto& c : classification->values)
      for (const auto& s : step->values)
        grid.push_back(
            {kStep + kJoin + kPreintegrated, s + kJoin + c, {{kStep, s}, {kPreintegrated, c}}});
  return grid;
}

std::string formatValue(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

}  // namespace

ExactForm exactForm(const std::string& technique) {
  // The technique table's own answer (reference/frame/shadow_technique.h), never a copy of it.
  return exactFormOf(parseTechniqueName(technique));
}

const char* exactFormName(ExactForm form) {
  switch (form) {
    case ExactForm::None:
      return "none";
    case ExactForm::Opaque:
      return "opaque";
    case ExactForm::Transmittance:
      return "transmittance";
  }
  return "none";
}

std::string ReferenceJob::describe() const {
  std::string s = std::string("reference ") + exactFormName(form) + " " + shadowModeName(mode);
  if (mode != ShadowMode::Exact) s += " render.step=" + formatValue(json(scene.render.stepVoxels));
  return s;
}

std::string PointJob::describe() const {
  return technique + (axis.empty() ? std::string(" (scene values)") : " " + axis + "=" + value);
}

std::string Plan::describeJob(size_t job) const {
  return job < references.size() ? references[job].describe()
                                 : points[job - references.size()].describe();
}

const std::vector<std::string>& sweepKeys() {
  static const std::vector<std::string> keys = {kStep,
                                                kPreintegrated,
                                                "technique.feeler_step",
                                                "technique.resolution",
                                                "technique.pcf",
                                                "technique.layers",
                                                "technique.epsilon",
                                                "technique.max_segment_samples",
                                                "technique.shadow_volume_resolution",
                                                "technique.tau",
                                                "technique.offset",
                                                "technique.bias",
                                                "technique.compression",
                                                "technique.build"};
  return keys;
}

std::vector<Axis> defaultAxes(const std::string& technique, glm::ivec3 dims) {
  const Axis step = axis(kStep, {"0.25", "0.5", "1"});
  // Crossed with the step (gridOf): pre-integration's gain is the larger step it affords.
  const Axis classification = axis(kPreintegrated, {"false", "true"});
  const Axis shadowVolume = axis("technique.shadow_volume_resolution",
                                 {shadowVolumeAt(dims, 4), shadowVolumeAt(dims, 2)});
  // By the technique's row: a cached technique's cost and error are the shadow volume's.
  const TechniqueInfo& info = techniqueInfo(parseTechniqueName(technique));
  if (info.cached && (info.lookup == ShadowLookup::FeelerOpaque ||
                      info.lookup == ShadowLookup::FeelerTransmittance))
    // The paper's per-cell feeler against the light sweep (shadow_volume_sweep.h).
    return {shadowVolume, axis("technique.build", {"feelers", "sweep"})};
  if (info.cached) return {shadowVolume};
  switch (info.lookup) {
    case ShadowLookup::One:
      return {step, classification};
    case ShadowLookup::FeelerOpaque:
    case ShadowLookup::FeelerTransmittance:
      return {step, classification, axis("technique.feeler_step", {"0.25", "0.5", "1", "2"})};
    case ShadowLookup::ShadowMap:
      return {step, classification, axis("technique.resolution", {"128", "256", "512", "1024"}),
              axis("technique.pcf", {"1", "3", "5"})};
    case ShadowLookup::DeepShadowMap:
      return {step, classification, axis("technique.layers", {"1", "2", "4", "8"}),
              axis("technique.epsilon", {"0", "1e-4", "1e-3", "1e-2", "0.1"}),
              axis("technique.max_segment_samples", {"16", "64", "255"}),
              axis("technique.resolution", {"128", "256", "512"}),
              // The alternatives at equal storage (greedy, the paper's, is the centre point).
              axis("technique.compression", {"avsm", "opacity-slices", "uncompressed"})};
  }
  return {};
}

Axis parseVary(const std::string& text) {
  const size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(kCommandLine, "--vary " + text, "expected key=v1,v2,...");
  Axis a;
  a.key = text.substr(0, eq);
  const auto& keys = sweepKeys();
  if (std::find(keys.begin(), keys.end(), a.key) == keys.end()) {
    std::string list;
    for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
    throw InputError(kCommandLine, "--vary " + a.key, "unknown sweep key (one of " + list + ")");
  }
  const std::string values = text.substr(eq + 1);
  size_t start = 0;
  while (start <= values.size()) {
    size_t comma = values.find(',', start);
    if (comma == std::string::npos) comma = values.size();
    std::string v = values.substr(start, comma - start);
    if (v.empty())
      throw InputError(kCommandLine, "--vary " + a.key,
                       "empty grid or empty value (expected v1,v2,...)");
    // A vector value (shadow_volume_resolution) is written AxBxC.
    if (v.find('x') != std::string::npos) {
      std::string json = "[";
      for (char c : v) json += c == 'x' ? ',' : c;
      v = json + "]";
    }
    a.values.push_back(v);
    start = comma + 1;
  }
  return a;
}

Scene baseScene(const Options& options) {
  return loadScene(options.scene, overridesFor(options, "none"));
}

std::vector<Axis> checkOptions(const Options& options) {
  std::vector<Axis> vary;
  for (const auto& v : options.vary) {
    Axis a = parseVary(v);
    for (const auto& b : vary)
      if (b.key == a.key) throw InputError(kCommandLine, "--vary " + a.key, "given twice");
    vary.push_back(a);
  }
  const std::vector<std::string> techniques = selectedTechniques(options);
  for (const auto& a : vary)
    if (std::none_of(techniques.begin(), techniques.end(),
                     [&](const std::string& t) { return takes(t, a.key); }))
      throw InputError(kCommandLine, "--vary " + a.key, "no selected technique takes this key");
  for (const auto& t : techniques) (void)overridesFor(options, t);
  return vary;
}

Plan makePlan(const Options& options, const PreparedScene& base) {
  Plan plan;
  plan.options = options;
  const std::vector<Axis> vary = checkOptions(options);
  const std::vector<std::string> techniques = selectedTechniques(options);
  std::set<std::string> seen;
  for (const auto& t : techniques) {
    std::vector<Axis> axes = defaultAxes(t, base.volume.dims);
    for (const auto& a : vary) {
      if (!takes(t, a.key)) continue;
      auto it =
          std::find_if(axes.begin(), axes.end(), [&](const Axis& b) { return b.key == a.key; });
      if (it != axes.end())
        *it = a;
      else
        axes.push_back(a);
    }
    const ExactForm form = exactForm(t);
    for (const GridPoint& g : gridOf(axes)) {
      PointJob p;
      p.technique = t;
      p.axis = g.axis;
      p.value = g.value;
      std::vector<Override> ov = overridesFor(options, t);
      ov.insert(ov.end(), g.overrides.begin(), g.overrides.end());
      p.scene = loadScene(options.scene, ov);
      p.colourReference = addReference(plan, base, p.scene, form, colourReferenceMode(form));
      p.shadowReference = addReference(plan, base, p.scene, form, ShadowMode::ExactShadows);
      json j = resolvedSceneJson(p.scene, base);
      j["frames"] = options.frames;
      j["references"] = {plan.references[size_t(p.colourReference)].key,
                         plan.references[size_t(p.shadowReference)].key};
      p.canonical = j.dump();
      p.key = hashText(p.canonical);
      // A value equal to the scene's is the base point again.
      if (!seen.insert(p.key).second) continue;
      plan.points.push_back(std::move(p));
    }
  }
  return plan;
}

std::string hashText(const std::string& text) {
  constexpr uint64_t kFnvOffset = 14695981039346656037ull, kFnvPrime = 1099511628211ull;
  uint64_t h = kFnvOffset;
  for (unsigned char c : text) h = (h ^ c) * kFnvPrime;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016" PRIx64, h);
  return buf;
}

json resolvedSceneJson(const Scene& scene, const PreparedScene& prepared) {
  json j = sceneToJson(scene);
  const Volume& v = prepared.volume;
  j["volume"]["resolved"] = {{"dims", {v.dims.x, v.dims.y, v.dims.z}},
                             {"spacing", {v.spacing.x, v.spacing.y, v.spacing.z}},
                             {"window", {prepared.window.x, prepared.window.y}}};
  // Keys that change no pixel (README: tile size, the SIMD march; parity's tolerances are no
  // render setting).
  j["render"].erase("tile_size");
  j["render"].erase("simd");
  j.erase("parity");
  return j;
}

}  // namespace vs::sweep
