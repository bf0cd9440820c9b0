#include "commands/sheet_command.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image_io.h"
#include "sheet_layout.h"
#include "sheet_render.h"

namespace {

// Nine cells of this size already make a sheet 9k pixels wide: beyond it is no contact sheet.
constexpr int kMaxSize = 1024;

void addOptions(CLI::App& a, SheetCommand& cmd) {
  a.add_option("scene", cmd.scene, "scene JSON file or builtin:<name>")->required();
  a.add_option("--out", cmd.out, "the sheet (.png or .exr)")->required();
  a.add_option("--size", cmd.size, "each technique's frame, pixels a side")
      ->check(CLI::Range(vs::sheet::kMinCell, kMaxSize))
      ->capture_default_str();
  a.add_option("--exact-size", cmd.exactSize,
               "the exact reference and the heat maps, pixels a side")
      ->check(CLI::Range(vs::sheet::kMinCell, kMaxSize))
      ->capture_default_str();
  a.add_option("--exact-error", cmd.exactError, "the reference's requested absolute error")
      ->check(CLI::Range(1e-9, 1.0))
      ->capture_default_str();
  a.add_option("--set", cmd.sets, "override a scene value: key=value (repeatable)");
  a.add_option("--threads", cmd.threads, "worker threads (0: all)")->check(CLI::Range(0, 4096));
  a.add_flag("--json", cmd.asJson, "print per technique ms per frame and error as JSON");
}

// "sheet: 3/17 shadow-map" on stderr, overwritten in place, only on a terminal.
void showProgress(int done, int total, const std::string& what) {
  if (::isatty(STDERR_FILENO) == 0) return;
  std::fprintf(stderr, "\r\033[Ksheet: %d/%d %s", done, total, what.c_str());
  if (done == total) std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
}

nlohmann::json resultJson(const SheetCommand& cmd, const vs::sheet::SheetResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& t : r.techniques)
    rows.push_back({{"technique", t.technique},
                    {"ms_per_frame", t.msPerFrame},
                    {"rmse", t.error.rmse},
                    {"max_abs", t.error.maxAbs},
                    {"mean_abs", t.error.meanAbs}});
  return {{"command", "sheet"},
          {"scene", cmd.scene},
          {"out", cmd.out},
          {"width", r.sheet.width},
          {"height", r.sheet.height},
          {"size", cmd.size},
          {"exact_size", cmd.exactSize},
          {"reference",
           {{"technique", vs::sheet::kReferenceTechnique},
            {"mode", "exact"},
            {"exact_error", cmd.exactError},
            {"ms", r.referenceMs}}},
          {"heat_scale", r.heatScale},
          {"techniques", rows}};
}

}  // namespace

void addSheetCommand(CLI::App& parent, SheetCommand& cmd) {
  cmd.app = parent.add_subcommand(
      "sheet", "contact sheet: every technique beside the exact reference, with error heat maps");
  addOptions(*cmd.app, cmd);
}

int runSheetCommand(const SheetCommand& cmd) {
  if (!vs::isSupportedImagePath(cmd.out))
    throw vs::InputError(cmd.out, "--out", "unsupported image extension (use .png or .exr)");
  // Checked before minutes of rendering; renamed into place only once written whole.
  vs::OutputBatch batch;
  vs::AtomicFile& file = batch.add(cmd.out, "--out");
  vs::sheet::SheetOptions o;
  o.scene = cmd.scene;
  for (const auto& s : cmd.sets) o.overrides.push_back(vs::parseOverride(s));
  o.size = cmd.size;
  o.exactSize = cmd.exactSize;
  o.exactError = cmd.exactError;
  o.threads = cmd.threads;
  const vs::sheet::SheetResult r = vs::sheet::renderSheet(o, showProgress);
  vs::writeImage(file, r.sheet);
  batch.commit();
  if (cmd.asJson)
    std::cout << resultJson(cmd, r).dump(2) << "\n";
  else
    std::printf("sheet of %s: %dx%d in %s\n", cmd.scene.c_str(), r.sheet.width, r.sheet.height,
                cmd.out.c_str());
  return 0;
}
