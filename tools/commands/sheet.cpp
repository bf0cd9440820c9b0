// `volshadow sheet`: a contact sheet of every technique on one scene beside the exact reference,
// with error heat maps (tools/sheet/); written only once all of it rendered.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/error.h"
#include "base/image_io.h"
#include "cli/scene_options.h"
#include "commands/commands.h"
#include "sheet_layout.h"
#include "sheet_render.h"

namespace vs::cli {
namespace {

// Nine cells of this size already make a sheet 9k pixels wide: beyond it is no contact sheet.
constexpr int kMaxSize = 1024;

struct SheetArgs {
  SceneOptions options;
  std::string out;
  int size = 128, exactSize = 64;
  double exactError = 1e-3;
};

void addSheetFlags(CLI::App& a, SheetArgs& args) {
  a.add_option("--out", args.out, "the sheet (.png or .exr)")->required();
  a.add_option("--size", args.size, "each technique's frame, pixels a side")
      ->check(CLI::Range(sheet::kMinCell, kMaxSize))
      ->capture_default_str();
  a.add_option("--exact-size", args.exactSize,
               "the exact reference and the heat maps, pixels a side")
      ->check(CLI::Range(sheet::kMinCell, kMaxSize))
      ->capture_default_str();
  a.add_option("--exact-error", args.exactError, "the reference's requested absolute error")
      ->check(CLI::Range(1e-9, 1.0))
      ->capture_default_str();
}

// "sheet: 3/17 shadow-map" on stderr, overwritten in place, only on a terminal.
void showProgress(int done, int total, const std::string& what) {
  if (::isatty(STDERR_FILENO) == 0) return;
  std::fprintf(stderr, "\r\033[Ksheet: %d/%d %s", done, total, what.c_str());
  if (done == total) std::fprintf(stderr, "\r\033[K");
  std::fflush(stderr);
}

nlohmann::json resultJson(const SheetArgs& args, const sheet::SheetResult& r) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& t : r.techniques)
    rows.push_back({{"technique", t.technique},
                    {"ms_per_frame", t.msPerFrame},
                    {"rmse", t.error.rmse},
                    {"max_abs", t.error.maxAbs},
                    {"mean_abs", t.error.meanAbs}});
  return {{"command", "sheet"},
          {"scene", args.options.scene},
          {"out", args.out},
          {"width", r.sheet.width},
          {"height", r.sheet.height},
          {"size", args.size},
          {"exact_size", args.exactSize},
          {"reference",
           {{"technique", sheet::kReferenceTechnique},
            {"mode", "exact"},
            {"exact_error", args.exactError},
            {"ms", r.referenceMs}}},
          {"heat_scale", r.heatScale},
          {"techniques", rows}};
}

int runSheet(const SheetArgs& args) {
  if (!isSupportedImagePath(args.out))
    throw InputError(args.out, "--out", "unsupported image extension (use .png or .exr)");
  // Checked before minutes of rendering; renamed into place only once written whole.
  OutputBatch batch;
  AtomicFile& file = batch.add(args.out, "--out");
  sheet::SheetOptions o;
  o.scene = args.options.scene;
  o.overrides = args.options.overrides();
  o.size = args.size;
  o.exactSize = args.exactSize;
  o.exactError = args.exactError;
  o.threads = args.options.threads;
  const sheet::SheetResult r = sheet::renderSheet(o, showProgress);
  writeImage(file, r.sheet);
  batch.commit();
  if (args.options.asJson)
    std::cout << resultJson(args, r).dump(2) << "\n";
  else
    std::printf("sheet of %s: %dx%d in %s\n", args.options.scene.c_str(), r.sheet.width,
                r.sheet.height, args.out.c_str());
  return 0;
}

}  // namespace

Command addSheetCommand(CLI::App& parent) {
  auto args = std::make_shared<SheetArgs>();
  CLI::App* app = parent.add_subcommand(
      "sheet", "contact sheet: every technique beside the exact reference, with error heat maps");
  args->options.addScene(*app);
  addSheetFlags(*app, *args);
  args->options.addSets(*app);
  args->options.addThreads(*app);
  args->options.addJson(*app, "print per technique ms per frame and error as JSON");
  return {app, [args] { return runSheet(*args); }, [args] { return args->options.scene; }};
}

}  // namespace vs::cli
