// What the render plan leaves out (issue 14): each skip is decided in the plan, counted in the
// frame's counters, and changes no output byte against `render.leave_out=false`, which runs
// every stage the scene names.
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "render_plan.h"
#include "test_util.h"

namespace vs::test {
namespace {

PreparedScene small(const std::string& name, const std::string& technique,
                    std::vector<std::pair<std::string, std::string>> extra = {}) {
  std::vector<std::pair<std::string, std::string>> sets = {
      {"render.width", "16"}, {"render.height", "16"}, {"technique.name", "\"" + technique + "\""}};
  sets.insert(sets.end(), extra.begin(), extra.end());
  return prepareScene(loadScene("builtin:" + name, sets));
}

struct Frame {
  Image image;
  RenderStats stats;
};

Frame renderWith(PreparedScene p, bool leaveOut, ShadowMode mode = ShadowMode::Discrete) {
  p.scene.render.leaveOut = leaveOut;
  Frame f;
  f.image = renderPrepared(p, mode, 0, &f.stats);
  return f;
}

uint64_t shadowLookups(const RenderStats& st) {
  return st.plan.stage("primary_march")->counters["shadow_lookups"].get<uint64_t>();
}

// Every value of every channel but `except`, bitwise; the channel lists must match.
::testing::AssertionResult sameChannels(const Image& a, const Image& b,
                                        const std::set<std::string>& except) {
  if (a.channels != b.channels || a.width != b.width || a.height != b.height)
    return ::testing::AssertionFailure() << "the images' shapes or channel lists differ";
  const size_t n = a.channels.size(), pixels = size_t(a.width) * a.height;
  for (size_t c = 0; c < n; ++c) {
    if (except.count(a.channels[c])) continue;
    for (size_t i = 0; i < pixels; ++i)
      if (std::memcmp(&a.pixels[i * n + c], &b.pixels[i * n + c], sizeof(float)) != 0)
        return ::testing::AssertionFailure()
               << "channel " << a.channels[c] << " differs at pixel " << i << ": "
               << a.pixels[i * n + c] << " vs " << b.pixels[i * n + c];
  }
  return ::testing::AssertionSuccess();
}

// Values of one channel over the pixels.
std::vector<float> channel(const Image& img, const std::string& name) {
  const int c = img.channelIndex(name);
  EXPECT_GE(c, 0) << name;
  std::vector<float> v;
  for (size_t i = 0; i < size_t(img.width) * img.height; ++i)
    v.push_back(img.pixels[i * img.channels.size() + size_t(c)]);
  return v;
}

// The channels a left-out shadow may change: S of the first sample (1 when left out) and the
// deep shadow map's layer count there (0). Everything else must be bitwise identical.
const std::set<std::string> kShadowChannels = {"shadow", "layers"};

TEST(PlanSkips, ShadingOffLeavesOutEveryTechniquesDataAndLookups) {
  for (const char* technique : {"rays", "rays-cached", "shadow-map", "deep-shadow-map"}) {
    PreparedScene p = small("synthetic", technique, {{"shading.enabled", "false"}});
    Frame on = renderWith(p, true), off = renderWith(p, false);
    EXPECT_TRUE(on.stats.plan.shadowLeftOut) << technique;
    EXPECT_EQ(on.stats.shadowBuiltWhat, "") << technique;
    EXPECT_FALSE(on.stats.plan.stage("shadow_factor")->runs) << technique;
    EXPECT_EQ(shadowLookups(on.stats), 0u) << technique;
    // The same frame with every stage run does the work the skip saves.
    EXPECT_EQ(off.stats.shadowBuiltWhat.empty(), std::string(technique) == "rays") << technique;
    EXPECT_GT(shadowLookups(off.stats), 0u) << technique;
    EXPECT_TRUE(sameChannels(on.image, off.image, kShadowChannels)) << technique;
    for (float s : channel(on.image, "shadow")) ASSERT_EQ(s, 1.0f) << technique;
  }
}

TEST(PlanSkips, ZeroDiffuseAndSpecularLeaveOutTheShadowAndChangeNoColour) {
  PreparedScene p =
      small("mixed", "deep-shadow-map", {{"shading.diffuse", "0"}, {"shading.specular", "0"}});
  Frame on = renderWith(p, true), off = renderWith(p, false);
  EXPECT_TRUE(on.stats.plan.shadowLeftOut);
  EXPECT_FALSE(on.stats.plan.stage("deep_shadow_map")->runs);
  EXPECT_FALSE(on.stats.plan.stage("mesh_depth_map")->runs);
  EXPECT_NE(on.stats.plan.stage("deep_shadow_map")->reason.find("diffuse and specular"),
            std::string::npos);
  EXPECT_EQ(shadowLookups(on.stats), 0u);
  EXPECT_GT(shadowLookups(off.stats), 0u);
  EXPECT_TRUE(sameChannels(on.image, off.image, kShadowChannels));
  // The control: the shadow channel is what the skip changes, so it must differ somewhere
  // (mixed's plane lies in the volume's shadow), or the exclusion above hides nothing.
  EXPECT_NE(channel(on.image, "shadow"), channel(off.image, "shadow"));
}

TEST(PlanSkips, ALitSceneKeepsItsShadowWork) {
  PreparedScene p = small("synthetic", "rays-cached");
  Frame on = renderWith(p, true);
  EXPECT_FALSE(on.stats.plan.shadowLeftOut);
  EXPECT_TRUE(on.stats.plan.stage("shadow_factor")->runs);
  EXPECT_GT(shadowLookups(on.stats), 0u);
  EXPECT_EQ(whyShadowScalesNothing(p.scene), "");
  p.scene.shading.specular = 0;  // diffuse alone is still scaled by S
  EXPECT_EQ(whyShadowScalesNothing(p.scene), "");
  p.scene.shading.enabled = false;
  EXPECT_NE(whyShadowScalesNothing(p.scene), "");
}

TEST(PlanSkips, ExactShadowsModeLeavesOutTheExactFactorWithTheSameColours) {
  PreparedScene p =
      small("synthetic", "rays",
            {{"render.width", "8"}, {"render.height", "8"}, {"shading.enabled", "false"}});
  Frame on = renderWith(p, true, ShadowMode::ExactShadows),
        off = renderWith(p, false, ShadowMode::ExactShadows);
  EXPECT_TRUE(on.stats.plan.shadowLeftOut);
  EXPECT_EQ(shadowLookups(on.stats), 0u);
  // shadow_error: the first sample's factor is exactly 1, with no error.
  std::set<std::string> except = kShadowChannels;
  except.insert("shadow_error");
  EXPECT_TRUE(sameChannels(on.image, off.image, except));
}

}  // namespace
}  // namespace vs::test
