#include "sweep_report.h"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "base/atomic_file.h"
#include "base/error.h"
#include "sweep_jobs.h"
#include "sweep_pareto.h"

#ifndef VOLSHADOW_SWEEP_PLOT
#define VOLSHADOW_SWEEP_PLOT "tools/sweep/plot_pareto.py"
#endif

namespace vs::sweep {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

// The plot runs with Debian's interpreter (python3-matplotlib); VOLSHADOW_PYTHON overrides it.
constexpr const char* kDefaultPython = "/usr/bin/python3";

const std::vector<std::string>& metricColumns() {
  static const std::vector<std::string> c = {"colour_rmse",
                                             "colour_mean_abs",
                                             "colour_max_abs",
                                             "colour_p999",
                                             "shadow_rmse",
                                             "shadow_mean_abs",
                                             "shadow_max_abs",
                                             "shadow_pixels",
                                             "reference_colour_estimate_max",
                                             "reference_colour_estimate_mean",
                                             "reference_shadow_estimate_max",
                                             "reference_shadow_estimate_mean"};
  return c;
}

// RFC 4180: a field with a comma, a quote or a line break is quoted, its quotes doubled.
std::string quoted(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string cell(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return quoted(v.get<std::string>());
  if (v.is_array()) {
    std::string s;
    for (const auto& e : v) s += (s.empty() ? "" : "x") + e.dump();
    return s;
  }
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v.get<double>());
    return buf;
  }
  return v.dump();
}

void writeText(AtomicFile& file, const std::string& text) {
  std::ofstream out(file.tempPath(), std::ios::binary);
  out << text;
  out.close();
  if (!out) throw InputError(file.targetPath(), "--out", "cannot write");
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

void drawPlot(const std::string& csvPath, AtomicFile& png, const std::string& title) {
  const char* env = std::getenv("VOLSHADOW_PYTHON");
  const std::string python = env && *env ? env : kDefaultPython;
  const std::string cmd = shellQuote(python) + " " + shellQuote(VOLSHADOW_SWEEP_PLOT) + " " +
                          shellQuote(csvPath) + " " + shellQuote(png.tempPath()) + " " +
                          shellQuote(title);
  if (std::system(cmd.c_str()) != 0 || !fs::exists(png.tempPath()))
    throw std::runtime_error("sweep: the plot failed (" + cmd +
                             "; needs python3-matplotlib; --no-plot skips it)");
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string paramsText(const json& row) {
  return row["axis"].get<std::string>().empty()
             ? std::string("scene values")
             : row["axis"].get<std::string>() + "=" + row["value"].get<std::string>();
}

std::string reportMarkdown(const Plan& plan, const json& rows, bool plot) {
  std::ostringstream md;
  const Options& o = plan.options;
  md << "# Error against run time: " << o.scene << "\n\n";
  md << "`volshadow sweep " << o.scene << " --technique " << o.technique;
  for (const auto& v : o.vary) md << " --vary " << v;
  for (const auto& s : o.sets) md << " --set " << s;
  if (!o.size.empty()) md << " --size " << o.size;
  md << " --frames " << o.frames << "`\n\n";
  md << "Error: colour (R, G, B, A) against the exact image of the technique's exact form "
        "(`--mode exact`); shadow: S at the first contributing "
        "sample against exact-shadows' S. Time: median ms per frame with the shadow data "
        "rebuilt every frame (`ms_total`), reused (`ms_render`), and the one-off build. "
        "Front: no other shadow technique's point has both less colour RMSE and less "
        "`ms_total` (`none` is measured against the unshadowed exact image and is not on "
        "it).\n\n";
  if (plot) md << "![Pareto plot](pareto.png)\n\n";
  md << "| front | technique | parameters | ms build | ms render | ms total | colour RMSE | mean "
        "abs | max abs | p99.9 | S RMSE | S max abs | reference estimate (colour max / S max) "
        "|\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& r : rows) {
    const json& m = r["metrics"];
    md << "| " << (r["pareto"].get<bool>() ? "**yes**" : "") << " | "
       << r["technique"].get<std::string>() << " | " << paramsText(r) << " | " << fmt(r["ms_build"])
       << " | " << fmt(r["ms_render"]) << " | " << fmt(r["ms_total"]) << " | "
       << fmt(m["colour_rmse"]) << " | " << fmt(m["colour_mean_abs"]) << " | "
       << fmt(m["colour_max_abs"]) << " | " << fmt(m["colour_p999"]) << " | "
       << fmt(m["shadow_rmse"]) << " | " << fmt(m["shadow_max_abs"]) << " | "
       << fmt(m["reference_colour_estimate_max"]) << " / "
       << fmt(m["reference_shadow_estimate_max"]) << " |\n";
  }
  md << "\n## The front\n\nEach strip: the reference, the technique's frame, and its colour "
        "error (max over R, G, B, A; black 0 to pale yellow at the point's max abs error).\n\n";
  for (const auto& r : rows) {
    if (!r["pareto"].get<bool>()) continue;
    const json& im = r["images"];
    md << "### " << r["technique"].get<std::string>() << ", " << paramsText(r) << "\n\n"
       << fmt(r["ms_total"]) << " ms, colour RMSE " << fmt(r["metrics"]["colour_rmse"])
       << ", error scale " << fmt(r["heat_map_scale"]) << "\n\n"
       << "![reference](" << im["reference"].get<std::string>() << ") ![frame]("
       << im["frame"].get<std::string>() << ") ![error](" << im["error"].get<std::string>()
       << ")\n\n";
  }
  return md.str();
}

}  // namespace

std::string sweepCsv(const json& rows) {
  std::ostringstream csv;
  csv << "technique,axis,value,exact_form,colour_reference_mode";
  for (const auto& k : sweepKeys()) csv << "," << k;
  csv << ",ms_build,ms_render,ms_total";
  for (const auto& k : metricColumns()) csv << "," << k;
  csv << ",pareto,key\n";
  for (const auto& r : rows) {
    csv << cell(r["technique"]) << "," << cell(r["axis"]) << "," << cell(r["value"]) << ","
        << cell(r["exact_form"]) << "," << cell(r["colour_reference"]["mode"]);
    for (const auto& k : sweepKeys())
      csv << "," << (r["params"].contains(k) ? cell(r["params"][k]) : "");
    csv << "," << cell(r["ms_build"]) << "," << cell(r["ms_render"]) << "," << cell(r["ms_total"]);
    for (const auto& k : metricColumns()) csv << "," << cell(r["metrics"][k]);
    csv << "," << (r["pareto"].get<bool>() ? 1 : 0) << "," << cell(r["key"]) << "\n";
  }
  return csv.str();
}

json mergeSweep(const Plan& plan) {
  json rows = json::array();
  for (size_t i = 0; i < plan.points.size(); ++i) rows.push_back(readPoint(plan, i));
  // `none` is measured against the unshadowed exact image (its error is the primary march's
  // alone), not against a shadow model: it is drawn but takes no part in the front.
  std::vector<Cost> costs;
  std::vector<size_t> eligible;
  for (size_t i = 0; i < rows.size(); ++i) {
    rows[i]["pareto"] = false;
    if (rows[i]["exact_form"] == exactFormName(ExactForm::None)) continue;
    eligible.push_back(i);
    costs.push_back(
        {rows[i]["metrics"][kParetoError].get<double>(), rows[i][kParetoTime].get<double>()});
  }
  const std::vector<bool> front = paretoFront(costs);
  for (size_t k = 0; k < eligible.size(); ++k) rows[eligible[k]]["pareto"] = bool(front[k]);
  const Options& o = plan.options;
  json j = {{"command", "sweep"},
            {"scene", o.scene},
            {"technique", o.technique},
            {"vary", o.vary},
            {"sets", o.sets},
            {"size", o.size},
            {"frames", o.frames},
            {"pareto", {{"error", kParetoError}, {"time", kParetoTime}}},
            {"rows", rows}};
  const fs::path dir(o.outDir);
  OutputBatch batch;
  AtomicFile& csv = batch.add((dir / "sweep.csv").string(), "--out");
  writeText(csv, sweepCsv(rows));
  writeText(batch.add((dir / "sweep.json").string(), "--out"), j.dump(2) + "\n");
  if (o.plot) drawPlot(csv.tempPath(), batch.add((dir / "pareto.png").string(), "--out"), o.scene);
  writeText(batch.add((dir / "report.md").string(), "--out"), reportMarkdown(plan, rows, o.plot));
  batch.commit();
  return j;
}

}  // namespace vs::sweep
