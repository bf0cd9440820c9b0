// `volshadow dsm-error`: the deep shadow map's own error over a grid of settings (see
// reference/analysis/dsm_error.h for what is measured, README "The deep shadow map's own error"):
// a table per setting, and with --out the maps, CSV, JSON and plots, all written or none.
#include "analysis/dsm_error.h"

#include <sys/wait.h>
#include <tbb/global_control.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/exit_codes.h"
#include "cli/output_dir.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "scene/scene.h"
#include "techniques/technique_table.h"

namespace vs::cli {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// matplotlib comes from the Debian package, so the system interpreter (not a pyenv on PATH).
constexpr const char* kPython = "/usr/bin/python3";
// Histogram bins: one decade split in kBinsPerDecade, from 10^kFirstDecade to 1; a bin below
// for the values under 10^kFirstDecade (0 included).
constexpr int kBinsPerDecade = 4;
constexpr int kFirstDecade = -8;

constexpr int kMaxVertices = 64;       // --k-max
constexpr int kMaxFloorStride = 8192;  // --floor-stride

struct DsmErrorArgs {
  SceneOptions options;
  std::vector<std::string> vary;
  std::string outDir;  // empty: print only
  int kMax = 8, floorStride = 0;
  bool plots = true;
};

struct VaryAxis {
  std::string key;
  std::vector<std::string> values;
};

std::vector<VaryAxis> parseVary(const std::vector<std::string>& vary) {
  std::vector<VaryAxis> axes;
  for (const std::string& v : vary) {
    size_t eq = v.find('=');
    if (eq == std::string::npos || eq == 0)
      throw vs::InputError("<command line>", "--vary " + v, "expected key=v1,v2,...");
    VaryAxis a{v.substr(0, eq), {}};
    std::string rest = v.substr(eq + 1);
    size_t start = 0;
    while (start <= rest.size()) {
      size_t comma = rest.find(',', start);
      std::string value = rest.substr(start, comma == std::string::npos ? comma : comma - start);
      if (value.empty())
        throw vs::InputError("<command line>", "--vary " + a.key,
                             "empty grid value (expected key=v1,v2,... with no empty value)");
      a.values.push_back(value);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    for (const VaryAxis& b : axes)
      if (b.key == a.key) throw vs::InputError("<command line>", "--vary " + a.key, "given twice");
    axes.push_back(a);
  }
  return axes;
}

struct Setting {
  std::string name;  // s000, s001, ...
  std::vector<vs::Override> vary;
  vs::Scene scene;
};

// Every grid point, its scene loaded (so an unknown key fails here, before any work); the
// first axis varies slowest.
std::vector<Setting> gridSettings(const std::string& sceneName, const DsmErrorArgs& args) {
  // The scene's deep shadow map (a built-in scene names no technique); --set may pick the
  // cached one.
  std::vector<vs::Override> base = {{"technique.name", "deep-shadow-map"}};
  for (const auto& o : args.options.overrides()) base.push_back(o);
  const std::vector<VaryAxis> axes = parseVary(args.vary);
  std::vector<std::vector<vs::Override>> points = {{}};
  for (const VaryAxis& a : axes) {
    std::vector<std::vector<vs::Override>> next;
    for (const auto& p : points)
      for (const auto& v : a.values) {
        next.push_back(p);
        next.back().push_back({a.key, v});
      }
    points.swap(next);
  }
  std::vector<Setting> settings;
  for (const auto& point : points) {
    Setting s;
    char name[16];
    std::snprintf(name, sizeof name, "s%03zu", settings.size());
    s.name = name;
    s.vary = point;
    std::vector<vs::Override> all = base;
    for (const auto& o : point) all.push_back(vs::parseOverride(o.key + "=" + o.value));
    try {
      s.scene = vs::loadScene(sceneName, all);
    } catch (const vs::InputError& e) {
      // A grid value at fault is named by its --vary key.
      for (const auto& o : point)
        if (e.field() == o.key || e.field().rfind(o.key, 0) == 0 ||
            o.key.rfind(e.field() + ".", 0) == 0)
          throw vs::InputError("<command line>", "--vary " + o.key,
                               "value '" + o.value + "': " + e.field() + ": " + e.message());
      throw;
    }
    if (vs::findTechnique(s.scene.technique.name)->map != vs::MapData::DeepShadowMap)
      throw vs::InputError(
          sceneName, "technique.name",
          "dsm-error measures a deep shadow map, got '" + s.scene.technique.name + "'");
    settings.push_back(std::move(s));
  }
  return settings;
}

json rowJson(const vs::DsmMethodRow& r) {
  return {{"method", r.method},
          {"k", r.k},
          {"floats_per_texel", 2 * r.k},
          {"texels", r.texels},
          {"linf_sampled_mean", r.linfMean},
          {"linf_sampled_p99", r.linfP99},
          {"linf_sampled_max", r.linfMax},
          {"l1_sampled_mean", r.l1Mean},
          {"linf_exact_mean", r.linfExactMean},
          {"linf_exact_max", r.linfExactMax},
          {"l1_exact_mean", r.l1ExactMean},
          {"floor_texels_linf_sampled_mean", r.floorTexelsLinfMean},
          {"floor_texels_linf_sampled_max", r.floorTexelsLinfMax}};
}

json settingJson(const Setting& s, const vs::DsmErrorReport& r) {
  json vary = json::object();
  for (const auto& o : s.vary) vary[o.key] = o.value;
  json rows = json::array();
  for (const auto& row : r.rows) rows.push_back(rowJson(row));
  const vs::TechniqueDesc& td = s.scene.technique;
  return {{"setting", s.name},
          {"vary", vary},
          {"technique",
           {{"compression", td.compression},
            {"layers", td.layers},
            {"epsilon", td.epsilon},
            {"max_segment_samples", td.maxSegmentSamples},
            {"feeler_step", td.feelerStepVoxels},
            {"resolution", td.mapResolution}}},
          {"map", {{"width", r.width}, {"height", r.height}}},
          {"texels_measured", r.texelsMeasured},
          {"layer_cut_texels", r.layerCutTexels},
          {"segment_cut_texels", r.segmentCutTexels},
          {"samples_per_texel_mean", r.samplesMean},
          {"samples_per_texel_max", r.samplesMax},
          {"exact_error_bound_max", r.exactBoundMax},
          {"floor", {{"stride", r.floorStride}, {"texels", r.floorTexels}}},
          {"own", rowJson(r.own)},
          {"rows", rows}};
}

const char* kCsvHeader =
    "setting,vary,method,k,floats_per_texel,texels,linf_sampled_mean,linf_sampled_p99,"
    "linf_sampled_max,l1_sampled_mean,linf_exact_mean,linf_exact_max,l1_exact_mean,"
    "floor_texels_linf_sampled_mean,floor_texels_linf_sampled_max\n";

std::string varyLabel(const Setting& s) {
  std::string out;
  for (const auto& o : s.vary) out += (out.empty() ? "" : ";") + o.key + "=" + o.value;
  return out;
}

void appendCsvRow(std::string& csv, const Setting& s, const vs::DsmMethodRow& r) {
  char buf[512];
  std::snprintf(buf, sizeof buf, ",%s,%d,%d,%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n",
                r.method.c_str(), r.k, 2 * r.k, r.texels, r.linfMean, r.linfP99, r.linfMax,
                r.l1Mean, r.linfExactMean, r.linfExactMax, r.l1ExactMean, r.floorTexelsLinfMean,
                r.floorTexelsLinfMax);
  csv += s.name + ",\"" + varyLabel(s) + "\"" + buf;
}

// Log-spaced counts of a map channel over the texels whose rays meet the volume.
void appendHistogram(std::string& csv, const Setting& s, const vs::Image& maps,
                     const std::string& channel) {
  const int c = maps.channelIndex(channel), samples = maps.channelIndex("samples");
  const int bins = -kFirstDecade * kBinsPerDecade + 1;
  std::vector<long> count(size_t(bins), 0);
  for (int y = 0; y < maps.height; ++y)
    for (int x = 0; x < maps.width; ++x) {
      if (maps.at(x, y, samples) == 0) continue;
      double v = maps.at(x, y, c);
      int b = v <= 0 ? 0 : int(std::floor((std::log10(v) - kFirstDecade) * kBinsPerDecade)) + 1;
      count[size_t(std::clamp(b, 0, bins - 1))]++;
    }
  for (int b = 0; b < bins; ++b) {
    double lo = b == 0 ? 0.0 : std::pow(10.0, kFirstDecade + double(b - 1) / kBinsPerDecade);
    double hi = std::pow(10.0, kFirstDecade + double(b) / kBinsPerDecade);
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s,%s,%.6g,%.6g,%ld\n", s.name.c_str(), channel.c_str(), lo, hi,
                  count[size_t(b)]);
    csv += buf;
  }
}

// One channel as a grey PNG scaled to the channel's maximum (the JSON gives the scale).
vs::Image greyMap(const vs::Image& maps, const std::string& channel, double& scale) {
  const int c = maps.channelIndex(channel);
  scale = 0;
  for (int y = 0; y < maps.height; ++y)
    for (int x = 0; x < maps.width; ++x) scale = std::max(scale, double(maps.at(x, y, c)));
  vs::Image img;
  img.width = maps.width, img.height = maps.height;
  img.channels = {"R", "G", "B", "A"};
  img.pixels.assign(size_t(img.width) * size_t(img.height) * 4, 1.0f);
  for (int y = 0; y < maps.height; ++y)
    for (int x = 0; x < maps.width; ++x) {
      float v = scale > 0 ? float(double(maps.at(x, y, c)) / scale) : 0.0f;
      for (int k = 0; k < 3; ++k) img.at(x, y, k) = v;
    }
  return img;
}

void requireFiniteMaps(const vs::Image& maps, const std::string& setting) {
  for (float v : maps.pixels)
    if (!std::isfinite(v))
      throw vs::NonFiniteError("dsm-error: a non-finite error in setting " + setting);
}

void writeText(vs::AtomicFile& file, const std::string& text) {
  std::ofstream out(file.tempPath(), std::ios::binary);
  out << text;
  out.close();
  if (!out) throw vs::InputError(file.targetPath(), "--out", "cannot write the file");
}

// Runs argv without a shell; throws when it does not exit 0.
void runProgram(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("dsm-error: fork failed for the plot script");
  if (pid == 0) {
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("dsm-error: the plot script " + argv[1] +
                             " failed (it needs /usr/bin/python3 with matplotlib; "
                             "--no-plots skips the plots)");
}

// A progress line on a terminal for a run over a second: settings done and the current one's
// texel rows.
class RowProgress {
 public:
  explicit RowProgress(size_t settings) : settings_(settings), start_(Clock::now()) {
    enabled_ = ::isatty(STDERR_FILENO) != 0;
  }
  ~RowProgress() {
    if (printed_) std::fprintf(stderr, "\n");
  }
  void setting(size_t s) { setting_ = s; }
  void operator()(size_t done, size_t total) {
    std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
    double s = std::chrono::duration<double>(Clock::now() - start_).count();
    if (!enabled_ || !lock.owns_lock() || s < 1.0) return;
    printed_ = true;
    std::fprintf(stderr, "\rdsm-error: setting %zu/%zu, texel rows %zu/%zu, %.1f s", setting_ + 1,
                 settings_, done, total, s);
    std::fflush(stderr);
  }

 private:
  using Clock = std::chrono::steady_clock;
  size_t settings_, setting_ = 0;
  Clock::time_point start_;
  std::mutex mutex_;
  bool enabled_ = false, printed_ = false;
};

void printTable(const Setting& s, const vs::DsmErrorReport& r) {
  const vs::TechniqueDesc& td = s.scene.technique;
  std::printf(
      "%s %s: %dx%d texels (%d meet the volume, %.0f samples mean, %d max), own build %s "
      "K=%d eps=%g: %d cut by layers, %d by the segment cap; exact bound %.1e\n",
      s.name.c_str(), varyLabel(s).c_str(), r.width, r.height, r.texelsMeasured, r.samplesMean,
      r.samplesMax, td.compression.c_str(), td.layers, td.epsilon, r.layerCutTexels,
      r.segmentCutTexels, r.exactBoundMax);
  std::printf("  %-15s %4s %9s %9s %9s %9s %9s %9s | floor texels (%d, stride %d): %9s\n", "method",
              "K", "Linf mean", "Linf p99", "Linf max", "L1 mean", "exact mean", "exact max",
              r.floorTexels, r.floorStride, "Linf mean");
  auto row = [](const vs::DsmMethodRow& m) {
    std::printf("  %-15s %4d %9.2e %9.2e %9.2e %9.2e %9.2e %9.2e | %9.2e\n", m.method.c_str(), m.k,
                m.linfMean, m.linfP99, m.linfMax, m.l1Mean, m.linfExactMean, m.linfExactMax,
                m.floorTexelsLinfMean);
  };
  for (const auto& m : r.rows) row(m);
}

// The output folder: created if missing, removed again if the run fails and leaves it empty.
class OutputDir {
 public:
  explicit OutputDir(const std::string& dir) : dir_(dir) {
    if (dir.empty()) return;
    std::error_code ec;
    created_ = !fs::exists(dir, ec);
    createOutputDir(dir);
  }
  ~OutputDir() {
    std::error_code ec;
    if (created_ && !kept_ && fs::is_empty(dir_, ec)) fs::remove(dir_, ec);
  }
  void keep() { kept_ = true; }
  std::string path(const std::string& name) const { return (fs::path(dir_) / name).string(); }

 private:
  std::string dir_;
  bool created_ = false, kept_ = false;
};

// The files under --out, every target checked writable before the work starts (none when no
// --out). Destroyed uncommitted, the temporaries go first, then the folder if it was made empty.
struct DsmOutputs {
  DsmOutputs(const DsmErrorArgs& args, const std::vector<Setting>& settings) : dir(args.outDir) {
    if (args.outDir.empty()) return;
    for (const char* f : {"summary.json", "summary.csv", "histogram.csv"}) add(f);
    if (args.plots)
      for (const char* f : {"error_vs_k.png", "histogram.png", "error_vs_setting.png"}) add(f);
    for (const Setting& s : settings)
      for (const char* f : {"_maps.exr", "_linf_sampled.png", "_linf_exact.png", "_vertices.png"})
        add(s.name + f);
  }
  void add(const std::string& name) { files[name] = &batch.add(dir.path(name), "--out"); }

  OutputDir dir;
  vs::OutputBatch batch;
  std::map<std::string, vs::AtomicFile*> files;
};

// What the settings add up to: the JSON rows, the CSV table and the histograms.
struct DsmTables {
  json settings = json::array();
  std::string csv = kCsvHeader, histogram = "setting,quantity,bin_lo,bin_hi,texels\n";
};

// One setting measured: its rows added to `tables`, its maps written, its table printed.
void measureSetting(const DsmErrorArgs& args, const Setting& s, RowProgress& progress,
                    DsmOutputs& outputs, DsmTables& tables) {
  vs::PreparedScene p = vs::prepareScene(s.scene);
  vs::DsmErrorOptions o;
  o.kMax = args.kMax;
  o.floorStride = args.floorStride;
  o.progress = [&](size_t d, size_t t) { progress(d, t); };
  vs::DsmErrorReport r = vs::analyseDeepShadowError(p, o);
  requireFiniteMaps(r.maps, s.name);
  json j = settingJson(s, r);
  for (const auto& row : r.rows) appendCsvRow(tables.csv, s, row);
  appendHistogram(tables.histogram, s, r.maps, "linf_sampled");
  appendHistogram(tables.histogram, s, r.maps, "linf_exact");
  if (!args.outDir.empty()) {
    vs::writeImage(*outputs.files[s.name + "_maps.exr"], r.maps);
    json scales = json::object();
    for (const char* c : {"linf_sampled", "linf_exact", "vertices"}) {
      double scale = 0;
      vs::writeImage(*outputs.files[s.name + "_" + c + ".png"], greyMap(r.maps, c, scale));
      scales[c] = scale;
    }
    j["png_white_is"] = scales;
  }
  if (!args.options.asJson) printTable(s, r);
  std::fflush(stdout);
  tables.settings.push_back(j);
}

// The summary, the tables and the plots written, then everything renamed into place.
void writeSummary(const DsmErrorArgs& args, const json& summary, const DsmTables& tables,
                  DsmOutputs& outputs) {
  auto& files = outputs.files;
  writeText(*files["summary.json"], summary.dump(2) + "\n");
  writeText(*files["summary.csv"], tables.csv);
  writeText(*files["histogram.csv"], tables.histogram);
  if (args.plots)
    runProgram({kPython, std::string(VOLSHADOW_TOOLS_DIR) + "/dsm_error_plot.py",
                files["summary.json"]->tempPath(), files["histogram.csv"]->tempPath(),
                files["error_vs_k.png"]->tempPath(), files["histogram.png"]->tempPath(),
                files["error_vs_setting.png"]->tempPath()});
  outputs.batch.commit();
  outputs.dir.keep();
}

int runDsmError(const DsmErrorArgs& args) {
  args.options.applyMemoryLimit();
  const std::vector<Setting> settings = gridSettings(args.options.scene, args);
  DsmOutputs outputs(args, settings);
  std::unique_ptr<tbb::global_control> threads;
  if (args.options.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(args.options.threads));
  DsmTables tables;
  RowProgress progress(settings.size());
  for (size_t k = 0; k < settings.size(); ++k) {
    progress.setting(k);
    measureSetting(args, settings[k], progress, outputs, tables);
  }
  const json summary = {
      {"command", "dsm-error"}, {"scene", args.options.scene}, {"settings", tables.settings}};
  if (!args.outDir.empty()) writeSummary(args, summary, tables, outputs);
  if (args.options.asJson) std::printf("%s\n", summary.dump(2).c_str());
  return vs::exit_code::kOk;
}

void addDsmErrorFlags(CLI::App& app, DsmErrorArgs& args) {
  app.add_option("--vary", args.vary, "a grid axis: key=v1,v2,... (repeatable)");
  app.add_option("--out", args.outDir, "folder for maps, CSV, JSON and plots");
  app.add_option("--k-max", args.kMax, "the K table's largest vertex count")
      ->check(CLI::Range(1, kMaxVertices))
      ->capture_default_str();
  app.add_option("--floor-stride", args.floorStride,
                 "the optimal floor on every n-th texel per axis (0: at most 1024 texels)")
      ->check(CLI::Range(0, kMaxFloorStride));
}

}  // namespace

Command addDsmErrorCommand(CLI::App& parent) {
  auto args = std::make_shared<DsmErrorArgs>();
  CLI::App* app = parent.add_subcommand(
      "dsm-error", "the deep shadow map's own error texel by texel: greedy, optimal, AVSM, slices");
  args->options.addScene(*app);
  args->options.addSets(*app);
  addDsmErrorFlags(*app, *args);
  args->options.addThreads(*app);
  args->options.addJson(*app, "print the summary as JSON");
  app->add_flag(
      "--no-plots", [args](int64_t) { args->plots = false; }, "skip the matplotlib plots");
  args->options.addMemoryLimit(*app);
  return {app, [args] { return runDsmError(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
