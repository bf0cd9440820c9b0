#include "sweep_jobs.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image_io.h"
#include "frame/prepared_scene.h"
#include "sweep_heat_map.h"
#include "sweep_metrics.h"

namespace vs::sweep {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::string readText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeText(AtomicFile& file, const std::string& text) {
  std::ofstream out(file.tempPath(), std::ios::binary);
  out << text;
  out.close();
  if (!out) throw InputError(file.targetPath(), "--out", "cannot write");
}

std::optional<json> readJson(const std::string& path) {
  if (!fs::exists(path)) return std::nullopt;
  try {
    return json::parse(readText(path));
  } catch (const json::exception&) {
    return std::nullopt;  // not ours or cut short: redo it
  }
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

json sceneValue(const Scene& scene, const std::string& key) {
  const json j = sceneToJson(scene);
  const size_t dot = key.find('.');
  const std::string group = key.substr(0, dot), name = key.substr(dot + 1);
  if (!j.contains(group) || !j[group].contains(name)) return nullptr;
  return j[group][name];
}

// The parameters of a point: every sweep key its technique takes, resolved.
json pointParams(const PointJob& p) {
  json params = json::object();
  for (const auto& key : sweepKeys()) {
    json v = sceneValue(p.scene, key);
    if (!v.is_null()) params[key] = v;
  }
  return params;
}

Image renderReference(const ReferenceJob& r, int threads, PreparedScene& prepared,
                      RenderStats& st) {
  prepared.scene = r.scene;
  refreshPreintegratedTable(prepared);
  RenderOptions opt;
  opt.mode = r.mode;
  opt.threads = threads;
  return renderFrame(prepared, opt, st);
}

void runReference(const Plan& plan, size_t i, PreparedScene& prepared) {
  const ReferenceJob& r = plan.references[i];
  RenderStats st;
  const Image img = renderReference(r, plan.options.threads, prepared, st);
  OutputBatch batch;
  writeImage(batch.add(referencePath(plan, i, ".exr"), "--out"), img);
  writeImage(batch.add(referencePath(plan, i, ".png"), "--out"), img);
  json meta = {{"key", r.key},
               {"describe", r.describe()},
               {"mode", shadowModeName(r.mode)},
               {"exact_form", exactFormName(r.form)},
               {"render_ms", st.renderMs},
               {"exact_error",
                {{"requested", r.scene.render.exactError},
                 {"colour_max", st.exactErrorMax},
                 {"colour_mean", st.exactErrorMean},
                 {"shadow_max", st.shadowErrorMax},
                 {"shadow_mean", st.shadowErrorMean}}},
               {"scene", r.canonical}};
  // The metadata last in the batch: its presence says the images are complete.
  writeText(batch.add(referencePath(plan, i, ".json"), "--out"), meta.dump(2) + "\n");
  batch.commit();
}

Image loadReference(const Plan& plan, size_t i, PreparedScene& prepared) {
  if (!jobDone(plan, i)) runReference(plan, i, prepared);
  return readImage(referencePath(plan, i, ".exr"));
}

struct Timing {
  double buildMs = 0, renderMs = 0, totalMs = 0;
  std::vector<double> renderFrames, totalFrames;
  std::string builtWhat;
};

// Warm-up (which builds the data: the one-off build), N frames with the data reused, then N
// with it rebuilt every frame (the paper's RC) where the technique keeps any.
Timing timePoint(const PreparedScene& prepared, int frames, int threads, Image& image) {
  Timing t;
  ShadowCache cache;
  RenderOptions opt;
  opt.threads = threads;
  opt.cache = &cache;
  RenderStats st;
  renderFrameInto(prepared, opt, image, st);
  t.buildMs = st.shadowBuildMs;
  t.builtWhat = st.shadowBuiltWhat;
  for (int f = 0; f < frames; ++f) {
    renderFrameInto(prepared, opt, image, st);
    t.renderFrames.push_back(st.renderMs);
  }
  t.renderMs = median(t.renderFrames);
  if (t.builtWhat.empty()) {
    // Nothing to rebuild: a frame costs its render.
    t.totalFrames = t.renderFrames;
  } else {
    opt.recomputeShadows = true;
    for (int f = 0; f < frames; ++f) {
      renderFrameInto(prepared, opt, image, st);
      t.totalFrames.push_back(st.renderMs + st.shadowBuildMs);
    }
  }
  t.totalMs = median(t.totalFrames);
  return t;
}

json metricsJson(const ErrorMetrics& m) {
  return {{"colour_rmse", m.rmse},
          {"colour_mean_abs", m.meanAbs},
          {"colour_max_abs", m.maxAbs},
          {"colour_p999", m.p999},
          {"shadow_rmse", m.shadowRmse},
          {"shadow_mean_abs", m.shadowMeanAbs},
          {"shadow_max_abs", m.shadowMaxAbs},
          {"shadow_pixels", m.shadowPixels},
          {"reference_colour_estimate_max", m.referenceColourMax},
          {"reference_colour_estimate_mean", m.referenceColourMean},
          {"reference_shadow_estimate_max", m.referenceShadowMax},
          {"reference_shadow_estimate_mean", m.referenceShadowMean}};
}

void runPoint(const Plan& plan, size_t i, PreparedScene& prepared) {
  const PointJob& p = plan.points[i];
  const size_t cr = size_t(p.colourReference), sr = size_t(p.shadowReference);
  const Image colourRef = loadReference(plan, cr, prepared);
  const Image shadowRef = cr == sr ? colourRef : loadReference(plan, sr, prepared);
  prepared.scene = p.scene;
  refreshPreintegratedTable(prepared);
  Image frame;
  const Timing t = timePoint(prepared, plan.options.frames, plan.options.threads, frame);
  const ErrorMetrics m = measureError(frame, colourRef, shadowRef);
  const std::string dir = plan.options.outDir;
  auto relative = [&](const std::string& path) { return fs::relative(path, dir).string(); };
  json rec = {
      {"key", p.key},
      {"technique", p.technique},
      {"axis", p.axis},
      {"value", p.value},
      {"params", pointParams(p)},
      {"exact_form", exactFormName(exactForm(p.technique))},
      {"colour_reference",
       {{"key", plan.references[cr].key}, {"mode", shadowModeName(plan.references[cr].mode)}}},
      {"shadow_reference",
       {{"key", plan.references[sr].key}, {"mode", shadowModeName(plan.references[sr].mode)}}},
      {"frames", plan.options.frames},
      {"built_what", t.builtWhat},
      {"ms_build", t.buildMs},
      {"ms_render", t.renderMs},
      {"ms_total", t.totalMs},
      {"ms_render_frames", t.renderFrames},
      {"ms_total_frames", t.totalFrames},
      {"metrics", metricsJson(m)},
      {"heat_map_scale", m.maxAbs},
      {"images",
       {{"reference", relative(referencePath(plan, cr, ".png"))},
        {"frame", relative(pointPath(plan, i, ".png"))},
        {"error", relative(pointPath(plan, i, "_error.png"))}}}};
  OutputBatch batch;
  writeImage(batch.add(pointPath(plan, i, ".png"), "--out"), frame);
  writeImage(batch.add(pointPath(plan, i, "_error.png"), "--out"),
             heatMap(frame, colourRef, m.maxAbs));
  writeText(batch.add(pointPath(plan, i, ".json"), "--out"), rec.dump(2) + "\n");
  batch.commit();
}

}  // namespace

void prepareOutDir(const std::string& outDir) {
  for (const char* sub : {"references", "points"}) {
    std::error_code ec;
    fs::create_directories(fs::path(outDir) / sub, ec);
    if (ec) throw InputError(outDir, "--out", "cannot create directory: " + ec.message());
  }
  checkWritable((fs::path(outDir) / "points" / "probe").string(), "--out");
}

std::string referencePath(const Plan& plan, size_t reference, const std::string& ext) {
  const ReferenceJob& r = plan.references[reference];
  return (fs::path(plan.options.outDir) / "references" /
          (std::string(shadowModeName(r.mode)) + "-" + exactFormName(r.form) + "-" + r.key + ext))
      .string();
}

std::string pointPath(const Plan& plan, size_t point, const std::string& suffix) {
  const PointJob& p = plan.points[point];
  return (fs::path(plan.options.outDir) / "points" / (p.technique + "-" + p.key + suffix)).string();
}

bool jobDone(const Plan& plan, size_t job) {
  if (job < plan.references.size()) {
    auto meta = readJson(referencePath(plan, job, ".json"));
    // The recorded scene guards against a hash collision as well as a stale file.
    return meta && meta->value("scene", "") == plan.references[job].canonical &&
           fs::exists(referencePath(plan, job, ".exr"));
  }
  const size_t i = job - plan.references.size();
  auto rec = readJson(pointPath(plan, i, ".json"));
  return rec && rec->value("key", "") == plan.points[i].key && rec->contains("metrics");
}

bool runJob(const Plan& plan, size_t job, PreparedScene& prepared) {
  if (jobDone(plan, job)) return false;
  if (job < plan.references.size())
    runReference(plan, job, prepared);
  else
    runPoint(plan, job - plan.references.size(), prepared);
  return true;
}

json readPoint(const Plan& plan, size_t point) {
  const std::string path = pointPath(plan, point, ".json");
  auto rec = readJson(path);
  if (!rec || rec->value("key", "") != plan.points[point].key)
    throw InputError(
        path, "",
        "missing or not this sweep's point (run its job: " + plan.points[point].describe() + ")");
  return *rec;
}

}  // namespace vs::sweep
