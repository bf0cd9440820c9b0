// @brief The sweep's plan: which techniques, which parameter grids (one axis at a time around
// the scene's values, not a cross product), and the jobs they make (references first, then
// points), every one named by a hash of what it renders so a re-run finds what is done.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "frame/renderer.h"
#include "frame/shadow_technique.h"
#include "scene/scene.h"

namespace vs::sweep {

// One axis of a grid: a scene key (`render.step` or `technique.<key>`) and its values as
// `--set` values.
struct Axis {
  std::string key;
  std::vector<std::string> values;
};

struct Options {
  std::string scene;
  std::string technique = "all";
  std::vector<std::string> vary;  // "key=v1,v2,..." as given
  std::vector<std::string> sets;  // --set, applied to every point (technique keys where taken)
  std::string size;               // "WxH"; empty: the scene's
  int frames = 3;                 // timed frames per point, after a warm-up
  int threads = 0;                // 0: all hardware threads
  std::string outDir = "sweep";
  bool asJson = false;
  bool plot = true;  // pareto.png through matplotlib
};

// Which exact quantity a technique approximates (reference/frame/shadow_technique.h, exactFormOf).
using vs::ExactForm;
ExactForm exactForm(const std::string& technique);
const char* exactFormName(ExactForm form);

// A reference image: one per exact form and mode (and render.step where the mode depends on it).
struct ReferenceJob {
  ExactForm form = ExactForm::None;
  ShadowMode mode = ShadowMode::Exact;
  Scene scene;            // the scene rendered (a representative technique of the form)
  std::string key;        // hash of `canonical`
  std::string canonical;  // the resolved scene minus what does not change the image
  std::string describe() const;
};

// A point: one technique at one grid point, with its references.
struct PointJob {
  std::string technique;
  std::string axis, value;  // the varied key and value; empty for the base point
  Scene scene;
  std::string key, canonical;
  int colourReference = -1, shadowReference = -1;  // indices into Plan::references
  std::string describe() const;
};

struct Plan {
  Options options;
  std::vector<ReferenceJob> references;
  std::vector<PointJob> points;
  size_t jobCount() const { return references.size() + points.size(); }
  std::string describeJob(size_t job) const;
};

// The keys a default grid or --vary may name.
const std::vector<std::string>& sweepKeys();
// The default grids of a technique on a volume of `dims` (shadow volumes at 1/4 and 1/2).
std::vector<Axis> defaultAxes(const std::string& technique, glm::ivec3 dims);
// Parses `--vary key=v1,v2`; a vector value is written AxBxC. Throws InputError naming --vary.
Axis parseVary(const std::string& text);
// Checks the flags that need no scene data (--technique, --vary, --size, --set technique.name):
// a bad one is refused before the volume loads. Returns the parsed --vary axes.
std::vector<Axis> checkOptions(const Options& options);
// Validates the options and builds every job's scene; throws InputError before any render.
Plan makePlan(const Options& options, const PreparedScene& base);
// The base scene of the sweep (--set, --size; technique none).
Scene baseScene(const Options& options);

// FNV-1a 64 of the text, as 16 hex digits.
std::string hashText(const std::string& text);
// The resolved scene as `volshadow info` prints it, minus the keys that change no pixel.
nlohmann::json resolvedSceneJson(const Scene& scene, const PreparedScene& prepared);

}  // namespace vs::sweep
