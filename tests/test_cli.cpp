// The command-line tool end to end: outputs, JSON statistics, and bad input that exits non-zero
// with one message naming file and field, and never creates or clobbers an output.
#include <cstdio>
#include <fstream>
#include <sstream>

#include "sweep_plan.h"
#include "techniques/technique_table.h"
#include "test_util.h"

namespace vs::test {
namespace {

CliRun run(const std::string& args) { return runCli(args); }

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeFile(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = outputDir("cli/" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
  }
  // Expects a failing run with exit code 1, a message naming `file` and `field`, and the
  // pre-existing output left byte for byte as it was.
  void expectRejected(const std::string& sceneArgs, const std::string& file,
                      const std::string& field) {
    std::string out = dir + "/out.png";
    writeFile(out, "previous image");
    CliRun r = run("render " + sceneArgs + " -o " + out);
    EXPECT_EQ(r.exitCode, 1) << r.output;
    EXPECT_NE(r.output.find(file), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(field), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
    EXPECT_EQ(readFile(out), "previous image");
    for (const auto& e : std::filesystem::directory_iterator(dir))
      EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
  std::string dir;
};

TEST_F(Cli, RenderWritesExrWithEveryChannelAndPrintsJsonStatistics) {
  std::string exr = dir + "/s.exr", png = dir + "/s.png";
  CliRun r = run("render builtin:synthetic --set render.width=48 --set render.height=40 -o " + exr +
                 " -o " + png + " --json");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["stats"]["rays"], 48 * 40);
  EXPECT_GT(j["stats"]["samples_per_second"].get<double>(), 0);
  for (const char* k : {"load", "build", "render", "write", "total"})
    EXPECT_TRUE(j["timings_ms"].contains(k)) << k;
  Image img = readImage(exr);
  EXPECT_EQ(img.width, 48);
  EXPECT_EQ(img.height, 40);
  for (const char* c : {"R", "G", "B", "A", "depth", "samples", "opacity"})
    EXPECT_GE(img.channelIndex(c), 0) << c;
  Image p = readImage(png);
  EXPECT_EQ(p.channels.size(), 4u);
}

TEST_F(Cli, InfoPrintsTheResolvedScene) {
  CliRun r = run("info builtin:engine --set render.width=100");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  nlohmann::json j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["render"]["width"], 100);
  EXPECT_EQ(j["volume"]["resolved"]["dims"], nlohmann::json({256, 256, 128}));
  EXPECT_TRUE(j["shading"].contains("shininess"));
}

TEST_F(Cli, ScenesListsTheBuiltins) {
  CliRun r = run("scenes");
  EXPECT_EQ(r.exitCode, 0);
  for (const char* n : {"synthetic", "balls", "engine", "cloud"})
    EXPECT_NE(r.output.find(std::string("builtin:") + n), std::string::npos);
}

// The scripts read their technique lists from `techniques --json`: exactly the table's rows, in
// its order, with the table's own columns.
TEST_F(Cli, TechniquesListsTheTableRows) {
  CliRun r = run("techniques --json");
  ASSERT_EQ(r.exitCode, 0) << r.output;
  const nlohmann::json rows = nlohmann::json::parse(r.output)["techniques"];
  ASSERT_EQ(rows.size(), kTechniques.size()) << r.output;
  for (size_t i = 0; i < kTechniques.size(); ++i) {
    const TechniqueInfo& row = kTechniques[i];
    EXPECT_EQ(rows[i]["name"], knownTechniques()[i]);
    EXPECT_EQ(rows[i]["name"], std::string(row.name));
    EXPECT_EQ(rows[i]["cached"], row.cached) << row.name;
    EXPECT_EQ(rows[i]["map"] == "shadow-map", row.map == MapData::ShadowMap) << row.name;
    EXPECT_EQ(rows[i]["map"] == "deep-shadow-map", row.map == MapData::DeepShadowMap) << row.name;
    EXPECT_EQ(rows[i]["exact"], sweep::exactFormName(row.exact)) << row.name;
    std::string keys;
    for (const auto& key : rows[i]["keys"]) {
      if (!keys.empty()) keys += ' ';
      keys += key.get<std::string>();
    }
    EXPECT_EQ(keys, std::string(row.keys)) << row.name;
  }
  CliRun text = run("techniques");
  ASSERT_EQ(text.exitCode, 0) << text.output;
  for (const std::string& name : knownTechniques())
    EXPECT_NE(text.output.find("\n" + name + " "), std::string::npos) << name;
}

TEST_F(Cli, MalformedJsonIsRejected) {
  writeFile(dir + "/bad.json", "{\"volume\": {\"builtin\": \"synthetic\"},, }");
  expectRejected(dir + "/bad.json", dir + "/bad.json", "malformed JSON");
}

TEST_F(Cli, ExactErrorOutOfRangeOrWithoutAnExactModeIsRejected) {
  const std::string out = dir + "/exact.exr";
  CliRun range = run("render builtin:synthetic -o " + out + " --mode exact --exact-error 5");
  EXPECT_EQ(range.exitCode, 1) << range.output;
  EXPECT_NE(range.output.find("render.exact_error"), std::string::npos) << range.output;
  CliRun discrete = run("render builtin:synthetic -o " + out + " --exact-error 1e-4");
  EXPECT_EQ(discrete.exitCode, 1) << discrete.output;
  EXPECT_NE(discrete.output.find("--exact-error"), std::string::npos) << discrete.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST_F(Cli, UnknownKeyIsRejected) {
  writeFile(dir + "/s.json", R"({"volume": {"builtin": "synthetic"}, "render": {"widht": 5}})");
  expectRejected(dir + "/s.json", "s.json", "render.widht");
}

TEST_F(Cli, WrongTypeAndOutOfRangeAreRejected) {
  expectRejected("builtin:synthetic --set render.width=wide", "builtin:synthetic", "render.width");
  expectRejected("builtin:synthetic --set render.step=-1", "builtin:synthetic", "render.step");
}

TEST_F(Cli, MissingVolumeFileIsRejected) {
  writeFile(dir + "/s.json", R"({"volume": {"file": "nowhere_8x8x8_uint8.raw"}})");
  expectRejected(dir + "/s.json", "nowhere_8x8x8_uint8.raw", "volume.file");
}

TEST_F(Cli, RawFileOfTheWrongSizeIsRejected) {
  writeFile(dir + "/v_4x4x4_uint8.raw", std::string(63, '\x10'));
  writeFile(dir + "/s.json", R"({"volume": {"file": "v_4x4x4_uint8.raw"}})");
  expectRejected(dir + "/s.json", "v_4x4x4_uint8.raw", "volume.dims");
}

TEST_F(Cli, NanVoxelIsRejected) {
  std::vector<float> v(8, 0.5f);
  v[5] = std::numeric_limits<float>::quiet_NaN();
  writeFile(dir + "/v_2x2x2_float32.raw", std::string(reinterpret_cast<char*>(v.data()), 32));
  writeFile(dir + "/s.json", R"({"volume": {"file": "v_2x2x2_float32.raw"}})");
  expectRejected(dir + "/s.json", "v_2x2x2_float32.raw", "voxel (1,0,1) is nan");
}

TEST_F(Cli, AbsurdDimensionsAreRejected) {
  writeFile(dir + "/s.json",
            R"({"volume": {"file": "v.raw", "dims": [0, 4, 4], "type": "uint8"}})");
  writeFile(dir + "/v.raw", "");
  expectRejected(dir + "/s.json", "s.json", "volume.dims");
}

TEST_F(Cli, UnwritableOutputIsRejectedBeforeRendering) {
  CliRun r = run("render builtin:synthetic -o " + dir + "/no/such/dir/out.exr");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("does not exist"), std::string::npos) << r.output;
  r = run("render builtin:synthetic -o " + dir + "/out.tiff");
  EXPECT_EQ(r.exitCode, 1) << r.output;
  EXPECT_NE(r.output.find("unsupported image extension"), std::string::npos) << r.output;
}

TEST_F(Cli, UsageErrorsExitWithTwo) {
  EXPECT_EQ(run("render").exitCode, 2);
  EXPECT_EQ(run("frobnicate").exitCode, 2);
  EXPECT_EQ(run("render builtin:synthetic -o x.png --threads -3").exitCode, 2);
}

}  // namespace
}  // namespace vs::test
