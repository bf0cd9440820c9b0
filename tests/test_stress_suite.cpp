// The stress suite (`volshadow stress --quick`) holds every invariant, and a broken invariant
// is reported as a failure rather than passing silently.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "stress.h"
#include "test_util.h"

namespace vs {
namespace {

using stress::Check;
using stress::Options;
using stress::Report;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

std::string describe(const stress::Row& r) {
  std::string out = r.caseName + " / " + r.technique + " / " + r.mode + ":";
  if (!r.error.empty()) out += " error: " + r.error;
  for (const Check& c : r.checks)
    if (!c.pass)
      out += " " + c.invariant + " = " + fmt(c.value) + " (limit " + fmt(c.limit) + "; " +
             c.detail + ")";
  return out;
}

TEST(StressSuite, QuickSubsetHoldsEveryInvariant) {
  Options o;
  o.quick = true;
  o.timeIsCost = false;   // speed is never asserted here; steps still are
  o.runBudgetMs = 60000;  // a hang guard only
  Report report = stress::runStress(o);
  ASSERT_GT(report.rows.size(), 100u);
  for (const auto& r : report.rows)
    if (!r.pass()) ADD_FAILURE() << describe(r);
}

TEST(StressSuite, PerturbedClosedFormFailsEveryRunItChecks) {
  Options o;
  o.only = "slab-alpha-0.5";
  o.timeIsCost = false;
  Report exact = stress::runStress(o);
  o.perturb = 1e-2;  // 1% off: far outside every tolerance
  Report broken = stress::runStress(o);
  ASSERT_EQ(exact.rows.size(), broken.rows.size());
  ASSERT_FALSE(broken.rows.empty());
  for (size_t i = 0; i < broken.rows.size(); ++i) {
    EXPECT_TRUE(exact.rows[i].pass()) << describe(exact.rows[i]);
    EXPECT_FALSE(broken.rows[i].pass()) << broken.rows[i].technique << " " << broken.rows[i].mode;
    const Check* h = broken.rows[i].headline();
    ASSERT_NE(h, nullptr);
    EXPECT_EQ(h->invariant, "slab closed form");
  }
  EXPECT_EQ(broken.failures(), broken.rows.size());
}

TEST(StressSuite, PerturbedBallQuadratureFailsEveryExactRun) {
  Options o;
  o.only = "ball";
  o.timeIsCost = false;
  o.perturb = 1e-2;
  Report broken = stress::runStress(o);
  size_t exactRuns = 0;
  for (const auto& r : broken.rows) {
    if (r.caseName != "ball" || r.mode != "exact") continue;
    ++exactRuns;
    ASSERT_NE(r.headline(), nullptr);
    EXPECT_EQ(r.headline()->invariant, "ball closed form") << describe(r);
    EXPECT_FALSE(r.pass());
  }
  EXPECT_EQ(exactRuns, knownTechniques().size());
}

TEST(StressSuite, PerturbedShadowClosedFormFails) {
  Options o;
  o.only = "study:slab-shadow";
  o.perturb = 1e-3;
  Report broken = stress::runStress(o);
  ASSERT_FALSE(broken.rows.empty());
  size_t checked = 0;
  for (const auto& r : broken.rows) {
    // S = 0 (alpha 1 - 1e-6 over a whole slab) stays 0 when scaled: no test there.
    if (r.caseName.find("a=0.5") == std::string::npos) continue;
    EXPECT_FALSE(r.pass()) << describe(r);
    ++checked;
  }
  EXPECT_EQ(checked, stress::suiteModes().size());
}

TEST(StressCli, JsonListsEveryTechniqueAndModeOfACaseAndExitsZeroWhenAllPass) {
  auto run = test::runCli("stress --only volume-1^3 --json");
  ASSERT_EQ(run.exitCode, 0) << run.output;
  auto doc = nlohmann::json::parse(run.output);
  EXPECT_EQ(doc["failures"], 0);
  size_t rows = 0;
  for (const auto& r : doc["rows"])
    if (r["case"] == "volume-1^3") {
      ++rows;
      EXPECT_TRUE(r["pass"].get<bool>());
      EXPECT_FALSE(r["checks"].empty());
    }
  EXPECT_EQ(rows, knownTechniques().size() * stress::suiteModes().size());
}

TEST(StressCli, OnlyMatchingNothingIsAnErrorNamingTheFlag) {
  auto run = test::runCli("stress --only no-such-case");
  EXPECT_EQ(run.exitCode, 1) << run.output;
  EXPECT_NE(run.output.find("--only"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("no-such-case"), std::string::npos) << run.output;
}

// A clean 2x2 frame: one pixel hit, three missed, all within the model's bounds.
Image cleanFrame() {
  Image img;
  img.width = img.height = 2;
  img.channels = frameChannels();
  img.pixels.assign(4 * img.channels.size(), 0.0f);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      img.at(x, y, img.channelIndex("depth")) = -1;
      img.at(x, y, img.channelIndex("light_distance")) = -1;
      img.at(x, y, img.channelIndex("shadow")) = 1;
      img.at(x, y, img.channelIndex("mesh_triangle")) = -1;
    }
  for (int c = 0; c < 3; ++c) img.at(0, 0, c) = 0.4f;
  img.at(0, 0, img.channelIndex("A")) = 0.5f;
  img.at(0, 0, img.channelIndex("opacity")) = 0.5f;
  img.at(0, 0, img.channelIndex("depth")) = 3;
  img.at(0, 0, img.channelIndex("light_distance")) = 7;
  img.at(0, 0, img.channelIndex("shadow")) = 0.25f;
  return img;
}

const Check& find(const std::vector<Check>& checks, const std::string& name) {
  for (const Check& c : checks)
    if (c.invariant == name) return c;
  throw std::runtime_error("no check " + name);
}

TEST(StressChecks, CleanFramePassesAndEachCorruptionFailsItsInvariant) {
  stress::FrameBounds b;  // max colour 1 per channel, clear background
  for (const Check& c : stress::checkFrame(cleanFrame(), b)) EXPECT_TRUE(c.pass) << c.invariant;

  struct Corruption {
    std::string channel;
    float value;
    std::string invariant;
  };
  const std::vector<Corruption> corruptions = {
      {"G", NAN, "finite"},
      {"layers", INFINITY, "finite"},
      {"A", 1.001f, "alpha in [0,1]"},
      {"opacity", -1e-3f, "alpha in [0,1]"},
      {"R", 0.51f, "colour bound"},  // opacity 0.5 * max colour 1 + 0.5 * background 0
      {"B", -0.01f, "colour bound"},
      {"shadow", 1.01f, "S in [0,1]"},
      {"shadow", -0.01f, "S in [0,1]"},
      {"light_distance", -1.0f, "light_distance"},  // a hit pixel must have one
  };
  for (const auto& k : corruptions) {
    Image img = cleanFrame();
    img.at(0, 0, img.channelIndex(k.channel)) = k.value;
    EXPECT_FALSE(find(stress::checkFrame(img, b), k.invariant).pass)
        << k.channel << " = " << k.value;
  }
  // A missed pixel with a light distance is as wrong as a hit without one.
  Image img = cleanFrame();
  img.at(1, 1, img.channelIndex("light_distance")) = 2;
  EXPECT_FALSE(find(stress::checkFrame(img, b), "light_distance").pass);
}

TEST(StressChecks, ColourBoundFollowsBackgroundAndShading) {
  // Opacity 0.5 over a background of 0.6: the bound is 0.5 * max + 0.5 * 0.6.
  stress::FrameBounds b;
  b.background[0] = 0.6;
  Image img = cleanFrame();
  img.at(0, 0, 0) = 0.79f;
  EXPECT_TRUE(find(stress::checkFrame(img, b), "colour bound").pass);
  img.at(0, 0, 0) = 0.81f;
  EXPECT_FALSE(find(stress::checkFrame(img, b), "colour bound").pass);
}

}  // namespace
}  // namespace vs
