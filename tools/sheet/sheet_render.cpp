#include "sheet_render.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "frame/shadow_technique.h"
#include "sheet_layout.h"
#include "sweep_heat_map.h"

namespace vs::sheet {
namespace {

constexpr int kLegendStrip = 4;  // the legend bar's height: a quarter of its cell

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

// The user's overrides that apply to `technique` (a technique parameter only to the techniques
// that take it, as bench-techniques does), then the technique and the frame size.
std::vector<Override> overridesFor(const SheetOptions& o, const std::string& technique, int size) {
  std::vector<Override> out;
  for (const Override& ov : o.overrides)
    if (ov.key.rfind("technique.", 0) != 0 || techniqueTakes(technique, ov.key.substr(10)))
      out.push_back(ov);
  out.push_back({"technique.name", technique});
  out.push_back({"render.width", std::to_string(size)});
  out.push_back({"render.height", std::to_string(size)});
  out.push_back({"render.exact_error", fmt("%.17g", o.exactError)});
  return out;
}

// One frame of `technique` at `size`: the prepared volume and tables are shared (only the
// technique and the frame size differ), the scene is loaded again so its overrides validate.
Image renderOne(PreparedScene& p, const SheetOptions& o, const std::string& technique, int size,
                ShadowMode mode, double& ms) {
  p.scene = loadScene(o.scene, overridesFor(o, technique, size));
  RenderOptions opt;
  opt.threads = o.threads;
  opt.mode = mode;
  RenderStats st;
  Image img = renderFrame(p, opt, st);
  requireFinite(img, technique + " on the contact sheet");
  ms = st.renderMs + st.shadowBuildMs;
  return img;
}

Tile frameTile(Image img, const std::string& name, const std::string& figures) {
  return {std::move(img), name, figures};
}

}  // namespace

Image heatLegend(int width, int height) {
  Image img;
  img.width = width;
  img.height = height;
  img.channels = {"R", "G", "B", "A"};
  img.pixels.assign(size_t(width) * size_t(height) * 4, 0.0f);  // A = 0: the background
  const int bar = std::max(1, height / kLegendStrip);
  for (int y = (height - bar) / 2; y < (height + bar) / 2; ++y)
    for (int x = 0; x < width; ++x) {
      const glm::vec3 c = sweep::heatColour(width > 1 ? float(x) / float(width - 1) : 0.0f);
      img.at(x, y, 0) = c.r;
      img.at(x, y, 1) = c.g;
      img.at(x, y, 2) = c.b;
      img.at(x, y, 3) = 1.0f;
    }
  return img;
}

SheetResult renderSheet(const SheetOptions& o, const SheetProgress& progress) {
  const std::vector<std::string>& techniques = knownTechniques();
  const int steps = 2 * int(techniques.size()) + 1;
  int step = 0;
  auto report = [&](const std::string& what) {
    if (progress) progress(step++, steps, what);
  };
  // The volume and its tables once, for the scene as given apart from technique parameters.
  std::vector<Override> base;
  for (const Override& ov : o.overrides)
    if (ov.key.rfind("technique.", 0) != 0) base.push_back(ov);
  // One prepared volume serves every technique of the sheet.
  PreparedScene p = prepareScene(loadScene(o.scene, base), CropTo::Content);

  SheetResult r;
  report("exact reference");
  r.reference = renderOne(p, o, kReferenceTechnique, o.exactSize, ShadowMode::Exact, r.referenceMs);
  std::vector<Image> frames, small;
  for (const std::string& t : techniques) {
    TechniqueFigures f;
    f.technique = t;
    report(t);
    frames.push_back(renderOne(p, o, t, o.size, ShadowMode::Discrete, f.msPerFrame));
    report(t + " at the reference's size");
    double ignored = 0;
    small.push_back(o.exactSize == o.size
                        ? frames.back()
                        : renderOne(p, o, t, o.exactSize, ShadowMode::Discrete, ignored));
    f.error = sweep::measureError(small.back(), r.reference, r.reference);
    r.heatScale = std::max(r.heatScale, f.error.maxAbs);
    r.techniques.push_back(f);
  }
  if (progress) progress(steps, steps, "composing");

  SheetContent c;
  c.title = o.scene + ": " + std::to_string(o.size) + " px frames, ms per frame (shadow data + " +
            "render); heat maps: colour error against the exact reference (" + kReferenceTechnique +
            ", " + std::to_string(o.exactSize) + " px)";
  // Its own a-posteriori error estimate (the largest over its pixels), the same in every row.
  const double referenceEstimate =
      r.techniques.empty() ? 0.0 : r.techniques.front().error.referenceColourMax;
  c.frames.push_back(
      frameTile(r.reference, "exact reference",
                fmt("%.0f ms", r.referenceMs) + fmt(", error < %.1g", referenceEstimate)));
  c.heatMaps.push_back(
      frameTile(heatLegend(o.size, o.size), "error scale", "0 to " + fmt("%.3g", r.heatScale)));
  for (size_t i = 0; i < techniques.size(); ++i) {
    const TechniqueFigures& f = r.techniques[i];
    c.frames.push_back(frameTile(frames[i], f.technique, fmt("%.1f ms", f.msPerFrame)));
    c.heatMaps.push_back(
        frameTile(sweep::heatMap(small[i], r.reference, r.heatScale), f.technique,
                  "RMSE " + fmt("%.2g", f.error.rmse) + ", max " + fmt("%.2g", f.error.maxAbs)));
  }
  r.sheet = composeSheet(c, o.size);
  return r;
}

}  // namespace vs::sheet
