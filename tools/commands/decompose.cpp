// `volshadow decompose`: the error decomposition of one technique on one scene (see
// reference/analysis/decompose.h): the shadow approximation and the primary march with their
// error bars, and the float error from the double twin (tools/cli/double_twin.h) on the
// discrete mode.
#include "analysis/decompose.h"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "base/atomic_file.h"
#include "base/image_io.h"
#include "cli/double_twin.h"
#include "cli/output_dir.h"
#include "cli/scene_options.h"
#include "commands/commands.h"

namespace vs::cli {
namespace {

using nlohmann::json;

struct DecomposeArgs {
  SceneOptions options;
  std::string technique, exactError, outDir, doubleBinary;
};

// The double twin: the flag's binary, or volshadow_double beside this executable. Its absence
// is a note when it was not asked for, an error when it was.
struct DoubleTwin {
  std::string binary;
  bool present = false;
};

DoubleTwin findTwin(const DecomposeArgs& args) {
  DoubleTwin twin;
  twin.binary = args.doubleBinary.empty() ? defaultDoubleBinary() : args.doubleBinary;
  twin.present = !args.doubleBinary.empty() || std::filesystem::exists(twin.binary);
  return twin;
}

// The three mode images and the twin's: what the errors are measured on.
struct DecomposeImages {
  DoubleTwin twin;
  Decomposition d;
  Image twinImage;  // the discrete mode in double; empty without the twin
  ErrorComponent floatError;
};

// All of them renamed into place together, or none; their paths by name.
json writeImages(const DecomposeArgs& args, const DecomposeImages& images) {
  json paths = json::object();
  std::vector<std::pair<const char*, const Image*>> all = {
      {"discrete", &images.d.discrete},
      {"exact-shadows", &images.d.exactShadows},
      {"exact", &images.d.exact}};
  if (images.twin.present) all.push_back({"discrete-double", &images.twinImage});
  OutputBatch batch;
  for (auto [name, img] : all) {
    const std::filesystem::path base = std::filesystem::path(args.outDir) / name;
    writeImage(batch.add(base.string() + ".exr", "--out"), *img);
    writeImage(batch.add(base.string() + ".png", "--out"), *img);
    paths[name] = {base.string() + ".exr", base.string() + ".png"};
  }
  batch.commit();
  return paths;
}

std::string floatNote(const DoubleTwin& twin) {
  return "not measured: no double twin at " + twin.binary +
         " (configure with -DVOLSHADOW_DOUBLE_TWIN=ON)";
}

json componentJson(const ErrorComponent& c) {
  return {{"max_abs", c.difference.maxAbs},
          {"mean_abs", c.difference.meanAbs},
          {"error_bar", c.errorBar}};
}

void printJson(const DecomposeArgs& args, const PreparedScene& p, const DecomposeImages& images,
               const json& paths) {
  const Decomposition& d = images.d;
  json j = {{"command", "decompose"},
            {"scene", args.options.scene},
            {"technique", args.technique},
            {"width", d.exact.width},
            {"height", d.exact.height},
            {"exact_error", p.scene.render.exactError},
            {"shadow_approximation", componentJson(d.shadowApproximation)},
            {"primary_march", componentJson(d.primaryMarch)},
            {"images", paths}};
  if (images.twin.present) {
    j["float"] = componentJson(images.floatError);
    j["float"]["mode"] = "discrete";
    j["float"]["double_binary"] = images.twin.binary;
  } else {
    j["float"] = floatNote(images.twin);
  }
  std::cout << j.dump(2) << "\n";
}

void printText(const DecomposeArgs& args, const DecomposeImages& images) {
  auto row = [](const char* what, const ErrorComponent& c) {
    std::printf("%-50s max %.3e  mean %.3e  (+- %.1e)\n", what, c.difference.maxAbs,
                c.difference.meanAbs, c.errorBar);
  };
  const Decomposition& d = images.d;
  std::printf("%s, %s, colour R G B A, %dx%d:\n", args.options.scene.c_str(),
              args.technique.c_str(), d.exact.width, d.exact.height);
  row("shadow approximation (discrete vs exact-shadows)", d.shadowApproximation);
  row("primary march (exact-shadows vs exact)", d.primaryMarch);
  if (images.twin.present)
    row("float (discrete: float build vs double build)", images.floatError);
  else
    std::printf("float error: %s\n", floatNote(images.twin).c_str());
}

int runDecompose(const DecomposeArgs& args) {
  std::vector<std::string> twinSets = args.options.sets;
  twinSets.push_back("technique.name=\"" + args.technique + "\"");
  if (!args.exactError.empty()) twinSets.push_back("render.exact_error=" + args.exactError);
  const PreparedScene p = prepareScene(loadScene(args.options.scene, parseOverrides(twinSets)));
  if (!args.outDir.empty()) createOutputDir(args.outDir);
  DecomposeImages images;
  images.twin = findTwin(args);
  if (images.twin.present) requireDoubleBinary(images.twin.binary);  // before minutes of rendering
  images.d = decompose(p, args.options.threads);
  if (images.twin.present) {
    images.twinImage = renderDoubleTwin(images.twin.binary, args.options.scene, twinSets,
                                        ShadowMode::Discrete, args.options.threads);
    images.floatError = floatError(images.d.discrete, images.twinImage);
  }
  const json paths = args.outDir.empty() ? json::object() : writeImages(args, images);
  if (args.options.asJson)
    printJson(args, p, images, paths);
  else
    printText(args, images);
  return 0;
}

}  // namespace

Command addDecomposeCommand(CLI::App& parent) {
  auto args = std::make_shared<DecomposeArgs>();
  CLI::App* app = parent.add_subcommand(
      "decompose", "a technique's error: shadow approximation and primary march, with error bars");
  args->options.addScene(*app);
  app->add_option("--technique", args->technique, "the shadow technique")->required();
  args->options.addSets(*app);
  app->add_option("--exact-error", args->exactError,
                  "requested absolute error of the exact images (default: the scene's)");
  app->add_option("--out", args->outDir, "folder for the images behind the errors (EXR + PNG)");
  app->add_option("--double-binary", args->doubleBinary,
                  "the reference built in double, for the float error (default: "
                  "volshadow_double beside this executable)");
  args->options.addThreads(*app);
  args->options.addJson(*app, "print the result as JSON");
  return {app, [args] { return runDecompose(*args); }, {}};
}

}  // namespace vs::cli
