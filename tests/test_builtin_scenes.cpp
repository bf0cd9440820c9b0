// Each built-in scene renders an image that is neither empty nor saturated.
#include <map>

#include "base/error.h"
#include "scene/builtin_scenes.h"
#include "test_util.h"

namespace vs::test {
namespace {

TEST(BuiltinScenes, EachRendersAnImageNeitherEmptyNorSaturated) {
  for (const auto& info : builtinScenes()) {
    SCOPED_TRACE(info.name);
    Scene s = loadScene("builtin:" + info.name, {{"render.width", "64"}, {"render.height", "64"}});
    Image img = render(s, generateBuiltinVolume(s.volume.source.builtin));
    const int op = img.channelIndex("opacity");
    size_t covered = 0, saturated = 0;
    double sum = 0, sumSq = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        if (img.at(x, y, op) > 0.05f) ++covered;
        float lum = (img.at(x, y, 0) + img.at(x, y, 1) + img.at(x, y, 2)) / 3.0f;
        if (lum >= 0.999f) ++saturated;
        sum += lum;
        sumSq += double(lum) * lum;
      }
    const double n = double(img.width) * img.height;
    const double mean = sum / n, stddev = std::sqrt(std::max(0.0, sumSq / n - mean * mean));
    EXPECT_GT(covered / n, 0.05);  // the volume is in view
    EXPECT_LT(covered / n, 0.98);  // and does not fill it all
    EXPECT_LT(saturated / n, 0.05);
    EXPECT_GT(stddev, 0.02);  // not a flat image
  }
}

TEST(BuiltinScenes, VolumesHaveTheDocumentedSizeAndRange) {
  const std::map<std::string, ivec3> dims = {{"synthetic", {128, 128, 128}},
                                             {"balls", {256, 256, 256}},
                                             {"engine", {256, 256, 128}},
                                             {"cloud", {160, 128, 128}}};
  for (const auto& [name, d] : dims) {
    RawGrid g = generateBuiltinVolume(name);
    EXPECT_EQ(g.dims, d) << name;
    auto [lo, hi] = std::minmax_element(g.values.begin(), g.values.end());
    EXPECT_GE(*lo, 0.0f);
    EXPECT_LE(*hi, 1.0f);
    EXPECT_GT(*hi, 0.3f) << name;
  }
}

TEST(BuiltinScenes, UnknownNameIsAnInputError) {
  try {
    loadScene("builtin:nope");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("builtin:nope"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("synthetic"), std::string::npos);  // lists the known
  }
}

// The intent of each built-in's defaults: a technique that casts shadows, and a light and camera
// that put them in view: many covered pixels have their first sample in shadow, and the image
// differs from the same scene unshadowed.
TEST(BuiltinScenes, EachDefaultCastsShadowsThatAreInView) {
  constexpr double kShadowedShare = 0.05;  // of the covered pixels, S < 0.5 at the first sample
  constexpr float kShadowed = 0.5f, kCovered = 0.05f;
  for (const auto& info : builtinScenes()) {
    SCOPED_TRACE(info.name);
    std::vector<Override> o = {
        {"render.width", "48"}, {"render.height", "48"}, {"technique.resolution", "128"}};
    Scene s = loadScene("builtin:" + info.name, o);
    EXPECT_NE(s.technique.name, "none");
    const RawGrid grid = generateBuiltinVolume(s.volume.source.builtin);
    Image img = render(s, grid);
    // `none` takes no technique keys: the same frame without the map's resolution.
    const std::vector<Override> none = {
        {"render.width", "48"}, {"render.height", "48"}, {"technique.name", "none"}};
    Image unshadowed = render(loadScene("builtin:" + info.name, none), grid);
    const int op = img.channelIndex("opacity"), sh = img.channelIndex("shadow");
    size_t covered = 0, shadowed = 0;
    double change = 0;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        if (img.at(x, y, op) <= kCovered) continue;
        ++covered;
        if (img.at(x, y, sh) < kShadowed) ++shadowed;
        change += std::abs(img.at(x, y, 0) - unshadowed.at(x, y, 0));
      }
    ASSERT_GT(covered, 0u);
    EXPECT_GT(double(shadowed) / double(covered), kShadowedShare);
    EXPECT_GT(change / double(covered), 0.02);  // the shadows darken what they fall on
  }
}

}  // namespace
}  // namespace vs::test
