// The contact sheet (volshadow sheet): its size follows the layout, every label strip carries
// text and an empty label none, the exact reference's heat map against itself is zero, and bad
// input exits non-zero naming the file and field with no sheet written.
#include <nlohmann/json.hpp>

#include "base/image_io.h"
#include "sheet_layout.h"
#include "sheet_render.h"
#include "sweep_heat_map.h"
#include "test_util.h"

namespace vs::test {
namespace {

using sheet::composeSheet;
using sheet::kBackground;
using sheet::makeLayout;

Image solid(int w, int h, float v) {
  Image img;
  img.width = w;
  img.height = h;
  img.channels = {"R", "G", "B", "A"};
  img.pixels.assign(size_t(w) * size_t(h) * 4, v);
  for (size_t i = 3; i < img.pixels.size(); i += 4) img.pixels[i] = 1.0f;
  return img;
}

sheet::SheetContent content(int columns, const std::string& label) {
  sheet::SheetContent c;
  c.title = label;
  for (int i = 0; i < columns; ++i) {
    c.frames.push_back({solid(8, 8, 0.5f), label, label});
    c.heatMaps.push_back({solid(8, 8, 0.25f), label, label});
  }
  return c;
}

// Pixels of the box that are not the sheet's background.
int inked(const Image& img, int x0, int y0, int w, int h) {
  int n = 0;
  for (int y = y0; y < y0 + h; ++y)
    for (int x = x0; x < x0 + w; ++x)
      if (img.at(x, y, 0) != kBackground) ++n;
  return n;
}

TEST(ContactSheet, SizeFollowsTheLayoutOfCellsLabelsAndTitle) {
  // Cell 32: pad 2, font 7 (its minimum), lines of 10 px, two-line labels 20 px, title 12 px.
  const sheet::SheetLayout l = makeLayout(3, 32);
  EXPECT_EQ(l.width(), 2 + 3 * (32 + 2));
  EXPECT_EQ(l.height(), 12 + 2 * (32 + 20 + 2) + 2);
  const Image img = composeSheet(content(3, "x"), 32);
  EXPECT_EQ(img.width, l.width());
  EXPECT_EQ(img.height, l.height());
  // Each tile lands in its cell, scaled to it.
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(img.at(l.cellX(c), l.cellY(0), 0), 0.5f);
    EXPECT_EQ(img.at(l.cellX(c) + 31, l.cellY(1) + 31, 0), 0.25f);
  }
  EXPECT_THROW(makeLayout(0, 32), std::invalid_argument);
}

TEST(ContactSheet, EveryLabelStripHasTextAndAnEmptyLabelNone) {
  const int cell = 64;
  const sheet::SheetLayout l = makeLayout(2, cell);
  const Image labelled = composeSheet(content(2, "shadow-map"), cell);
  const Image blank = composeSheet(content(2, ""), cell);
  for (int row = 0; row < sheet::kRows; ++row)
    for (int c = 0; c < 2; ++c)
      for (int line = 0; line < sheet::kLabelLines; ++line) {
        const int y = l.labelY(row) + line * l.lineHeight;
        EXPECT_GT(inked(labelled, l.cellX(c), y, cell, l.lineHeight), 0) << row << c << line;
        EXPECT_EQ(inked(blank, l.cellX(c), y, cell, l.lineHeight), 0) << row << c << line;
      }
  EXPECT_GT(inked(labelled, 0, 0, l.width(), l.titleHeight()), 0);
  EXPECT_EQ(inked(blank, 0, 0, l.width(), l.titleHeight()), 0);
}

TEST(ContactSheet, HeatMapOfTheExactReferenceAgainstItselfIsZero) {
  RenderOptions opt;
  opt.mode = ShadowMode::Exact;
  RenderStats st;
  const PreparedScene p =
      prepareScene(loadScene("builtin:synthetic", {{"render.width", "16"},
                                                   {"render.height", "16"},
                                                   {"technique.name", sheet::kReferenceTechnique},
                                                   {"render.exact_error", "1e-2"}}));
  const Image ref = renderFrame(p, opt, st);
  const glm::vec3 zero = sweep::heatColour(0.0f);
  const Image self = sweep::heatMap(ref, ref, 1.0);
  for (size_t i = 0; i < self.pixels.size(); i += 4) {
    ASSERT_EQ(self.pixels[i], zero.r) << i;
    ASSERT_EQ(self.pixels[i + 1], zero.g) << i;
    ASSERT_EQ(self.pixels[i + 2], zero.b) << i;
  }
  EXPECT_EQ(sweep::measureError(ref, ref, ref).rmse, 0.0);
  // The map is not zero whatever it is given: a pixel off by the scale takes the ramp's top.
  Image off = ref;
  off.at(3, 5, 0) += 0.5f;
  const Image one = sweep::heatMap(off, ref, 0.5);
  EXPECT_EQ(one.at(3, 5, 0), sweep::heatColour(1.0f).r);
  EXPECT_EQ(one.at(4, 5, 0), zero.r);
}

// Tiny frames and coarse shadow data: the whole sheet in under a second.
const std::string kTiny =
    " --size 16 --exact-size 16 --exact-error 1e-2 --set technique.resolution=32"
    " --set 'technique.shadow_volume_resolution=[16,16,16]'";

class ContactSheetCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = outputDir("sheet/" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  bool folderEmpty() const { return std::filesystem::is_empty(dir); }
  std::string dir;
};

TEST_F(ContactSheetCli, WritesEveryTechniqueAndPrintsTheirFiguresAsJson) {
  const std::string out = dir + "/s.png";
  CliRun r = runCli("sheet builtin:synthetic" + kTiny + " --out " + out + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  ASSERT_EQ(j["techniques"].size(), knownTechniques().size());
  for (const auto& t : j["techniques"]) {
    EXPECT_GE(t["ms_per_frame"].get<double>(), 0.0);
    EXPECT_LE(t["rmse"].get<double>(), t["max_abs"].get<double>());
  }
  // `none` has no shadow: it differs from the shadowed reference.
  EXPECT_GT(j["techniques"][0]["max_abs"].get<double>(), 0.0);
  const Image img = readImage(out);
  const sheet::SheetLayout l = makeLayout(int(knownTechniques().size()) + 1, 16);
  EXPECT_EQ(img.width, l.width());
  EXPECT_EQ(img.height, l.height());
}

TEST_F(ContactSheetCli, BadSceneExitsNonZeroNamingItAndWritesNoSheet) {
  CliRun r = runCli("sheet builtin:nosuchscene" + kTiny + " --out " + dir + "/s.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("nosuchscene"), std::string::npos) << r.output;
  EXPECT_TRUE(folderEmpty());
}

TEST_F(ContactSheetCli, UnwritableOutExitsNonZeroNamingTheFieldAndWritesNothing) {
  CliRun r = runCli("sheet builtin:synthetic" + kTiny + " --out " + dir + "/missing/s.png");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("--out"), std::string::npos) << r.output;
  EXPECT_TRUE(folderEmpty());
}

}  // namespace
}  // namespace vs::test
