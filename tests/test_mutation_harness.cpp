// The mutation harness (tools/mutate): mutants come from the real shader sources, and each is
// classified by what parity says about it. The full campaign is a documented command (README,
// "Mutation score"); these runs use one mutant each on the smallest suite.
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "test_util.h"

namespace vs {
namespace {

// Each test's campaign in a folder of its own: ctest runs the tests in parallel, and a campaign
// folder holds the state --resume reads.
std::string campaignDir() {
  return test::outputDir(std::string("mutate/") +
                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
}

std::string mutateCommand(const std::string& args) {
  return std::string(VOLSHADOW_SOURCE_DIR) + "/tools/mutate --volshadow " + VOLSHADOW_CLI +
         " --out " + campaignDir() + " " + args;
}

nlohmann::json runMutate(const std::string& args) {
  test::CliRun r = test::runCommand(mutateCommand(args + " --json"));
  EXPECT_EQ(r.exitCode, 0) << r.output;
  // Progress goes to stderr only on a terminal, so the output is the JSON document.
  return nlohmann::json::parse(r.output.substr(r.output.find('{')));
}

std::vector<std::string> shaderLines(const std::string& file) {
  std::ifstream in(std::string(VOLSHADOW_SOURCE_DIR) + "/shaders/" + file);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::string trimmed(const std::string& s) {
  size_t b = s.find_first_not_of(" \t"), e = s.find_last_not_of(" \t");
  return b == std::string::npos ? "" : s.substr(b, e - b + 1);
}

TEST(MutationHarness, MutantsAreGeneratedFromTheShaderSourcesInEveryOperatorClass) {
  nlohmann::json all = runMutate("--list --all");
  nlohmann::json sample = runMutate("--list");
  EXPECT_GE(sample["mutants"].size(), 40u);  // the default campaign
  EXPECT_EQ(all["mutants"].size(), all["generated"].get<size_t>());
  std::set<std::string> kinds, ids;
  for (const auto& m : all["mutants"]) {
    kinds.insert(m["operator"].get<std::string>());
    ids.insert(m["id"].get<std::string>());
    // The edited line is the source's line, and the edit changes it.
    std::vector<std::string> lines = shaderLines(m["file"]);
    const size_t line = m["line"];
    ASSERT_LE(line, lines.size()) << m.dump();
    EXPECT_EQ(trimmed(lines[line - 1]), m["original"].get<std::string>()) << m.dump();
    EXPECT_NE(m["original"], m["mutated"]) << m.dump();
  }
  EXPECT_EQ(ids.size(), all["mutants"].size()) << "mutant ids must be unique";
  for (const char* k : {"AOR", "ROR", "LCR", "CONST+1%", "CONST+0.1%", "INDEX+1", "CLAMP-REMOVED",
                        "MINMAX", "PRECISE-REMOVED"})
    EXPECT_TRUE(kinds.count(k)) << k;
}

TEST(MutationHarness, MutantsOfPlantedFaultAndTraceBlocksAreNotGenerated) {
  // Those blocks compile only for the fault variants and the localising trace: an edit there
  // cannot change an image, so it would be an equivalent mutant by construction.
  nlohmann::json all = runMutate("--list --all");
  for (const auto& m : all["mutants"]) {
    std::vector<std::string> lines = shaderLines(m["file"]);
    int depth = 0;
    for (size_t i = 0; i + 1 < m["line"].get<size_t>(); ++i) {
      const std::string l = trimmed(lines[i]);
      if (l.rfind("#ifdef VS_FAULT_", 0) == 0 || l.rfind("#ifdef VS_TRACE", 0) == 0)
        depth = 1;
      else if (depth > 0 && (l.rfind("#endif", 0) == 0 || l.rfind("#else", 0) == 0))
        depth = 0;
    }
    EXPECT_EQ(depth, 0) << m.dump();
  }
}

TEST(MutationHarness, ParityKillsAFlippedCameraRay) {
  // `+ sy` -> `- sy` in the perspective ray direction mirrors the image vertically.
  nlohmann::json r = runMutate(
      "--filter raycaster.glsl --filter AOR --filter 'd = forwardWorld' --filter '- sy * "
      "tanHalfFovY' --all "
      "--scenes synthetic --techniques none");
  ASSERT_EQ(r["mutants"].size(), 1u) << r.dump(2);
  EXPECT_EQ(r["mutants"][0]["status"], "killed") << r.dump(2);
  EXPECT_EQ(r["summary"]["score"], 1.0);
}

TEST(MutationHarness, AMutantThatDoesNotCompileIsStillbornAndNotScored) {
  // A matrix divided by a vector is not GLSL.
  nlohmann::json r = runMutate(
      "--filter box.vert.glsl --filter AOR --filter 'clipFromWorld /' --all --scenes synthetic "
      "--techniques none");
  ASSERT_EQ(r["mutants"].size(), 1u) << r.dump(2);
  EXPECT_EQ(r["mutants"][0]["status"], "stillborn") << r.dump(2);
  EXPECT_EQ(r["summary"]["stillborn"], 1);
  EXPECT_EQ(r["summary"]["killed"], 0);
}

TEST(MutationHarness, AMutantTheSuiteNeverRunsSurvivesAndIsListedUnexplained) {
  // The shadow map's PCF code does not run for technique `none`: the suite cannot see the edit.
  nlohmann::json r = runMutate(
      "--filter shadow_map.glsl --filter ROR --filter 'dj <= pcfSize' --all --scenes synthetic "
      "--techniques none");
  ASSERT_EQ(r["mutants"].size(), 1u) << r.dump(2);
  EXPECT_EQ(r["mutants"][0]["status"], "survived") << r.dump(2);
  EXPECT_EQ(r["summary"]["unexplained_survivors"], 1);
  EXPECT_EQ(r["summary"]["score"], 0.0);
  std::ifstream report(campaignDir() + "/report.md");
  std::stringstream text;
  text << report.rdbuf();
  EXPECT_NE(text.str().find("UNEXPLAINED"), std::string::npos) << text.str();
}

TEST(MutationHarness, AResumedCampaignKeepsTheMutantsItFinished) {
  const std::string one =
      "--filter box.vert.glsl --filter AOR --filter 'clipFromWorld /' --all --scenes synthetic "
      "--techniques none";
  nlohmann::json first = runMutate(one);
  // The second run's mutants of that line include the first one: its record is reused as is.
  nlohmann::json resumed = runMutate(
      "--filter box.vert.glsl --filter 'clipFromWorld' --all --scenes synthetic --techniques "
      "none --resume");
  EXPECT_GT(resumed["mutants"].size(), 1u);
  ASSERT_EQ(first["mutants"].size(), 1u);
  bool reused = false;
  for (const auto& m : resumed["mutants"])
    if (m["id"] == first["mutants"][0]["id"]) reused = m == first["mutants"][0];
  EXPECT_TRUE(reused) << resumed.dump(2);
}

}  // namespace
}  // namespace vs
