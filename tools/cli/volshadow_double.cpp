// volshadow_double: one frame of the CPU reference compiled with VOLSHADOW_DOUBLE (Real =
// double), for `volshadow decompose`'s float error: the same scene, overrides and mode as the
// float build, written to EXR. Exit codes as volshadow's (exit_codes.h).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "base/error.h"
#include "base/image_io.h"
#include "cli/exit_codes.h"
#include "cli/scene_options.h"
#include "frame/renderer.h"
#include "scene/scene.h"

int main(int argc, char** argv) {
  static_assert(sizeof(vs::Real) == sizeof(double), "volshadow_double needs VOLSHADOW_DOUBLE");
  CLI::App app{"volshadow_double: one frame of the double-precision reference to EXR"};
  vs::cli::SceneOptions options;
  std::string out, mode = "discrete";
  options.addScene(app);
  app.add_option("-o,--output", out, "output .exr")->required();
  options.addSets(app);
  app.add_option("--mode", mode, "discrete, exact-shadows or exact")
      ->check(CLI::IsMember({"discrete", "exact-shadows", "exact"}));
  options.addThreads(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? vs::exit_code::kOk : vs::exit_code::kUsage;
  }
  try {
    vs::PreparedScene p = vs::prepareScene(vs::loadScene(options.scene, options.overrides()));
    vs::RenderOptions opt;
    opt.mode = vs::parseShadowMode(mode);
    opt.threads = options.threads;
    vs::RenderStats st;
    vs::writeImage(out, vs::renderFrame(p, opt, st));
  } catch (const vs::InputError& e) {
    std::fprintf(stderr, "volshadow_double: error: %s\n", vs::withFile(e, options.scene).what());
    return vs::exit_code::kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "volshadow_double: internal error: %s\n", e.what());
    return vs::exit_code::kInternal;
  }
  return vs::exit_code::kOk;
}
