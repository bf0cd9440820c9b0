// `volshadow sweep`: the error metrics against hand-made images and an independent render, the
// Pareto marks on a hand-made set, the CSV and JSON rows, resume and the reference cache, bad
// input that leaves no partial report, and the jobs and MPI runs that give the same rows.
#include <cmath>
#include <fstream>
#include <sstream>

#include "sweep_metrics.h"
#include "sweep_pareto.h"
#include "sweep_report.h"
#include "test_util.h"

namespace vs::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The tests' scene: a 16^3 ball above a slab (kTinyScene in the test's folder), so a run
// costs little more than the tool's start.
constexpr int kTinyDims = 16;
const std::string kTinyScene = "ball.json";
const std::string kTinyVolume = "ball_16x16x16_float32.raw";

void writeTinyScene(const std::string& dir) {
  std::vector<float> v(size_t(kTinyDims) * kTinyDims * kTinyDims);
  for (int z = 0; z < kTinyDims; ++z)
    for (int y = 0; y < kTinyDims; ++y)
      for (int x = 0; x < kTinyDims; ++x) {
        const double r =
            std::sqrt((x - 8.0) * (x - 8.0) + (y - 10.0) * (y - 10.0) + (z - 8.0) * (z - 8.0));
        const float ball = float(std::clamp(5.0 - r, 0.0, 1.0));
        v[(size_t(z) * kTinyDims + size_t(y)) * kTinyDims + size_t(x)] = y < 3 ? 1.0f : ball;
      }
  std::ofstream(dir + "/" + kTinyVolume, std::ios::binary)
      .write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(float)));
  std::ofstream(dir + "/" + kTinyScene) << "{\"volume\": {\"file\": \"" << kTinyVolume << "\"}}";
}

// Two points of `none` at 16x16, one timed frame (the classification held at the scene's).
std::string tinySweep(const std::string& dir) {
  return "sweep " + dir + "/" + kTinyScene +
         " --technique none --vary render.step=0.5,1 --vary transfer_function.preintegrated=false"
         " --size 16x16 --frames 1";
}
// Two points of a shadow technique (the front is among shadow techniques).
std::string tinyShadowSweep(const std::string& dir) {
  return "sweep " + dir + "/" + kTinyScene +
         " --technique rays-opaque --vary render.step=0.5,1 --vary technique.feeler_step=0.5 "
         "--vary transfer_function.preintegrated=false --size 16x16 --frames 1";
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::vector<std::string>> readCsv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(readFile(path));
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream ls(line);
    while (std::getline(ls, cell, ',')) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

int column(const std::vector<std::vector<std::string>>& csv, const std::string& name) {
  const auto& h = csv.at(0);
  auto it = std::find(h.begin(), h.end(), name);
  return it == h.end() ? -1 : int(it - h.begin());
}

// The rows without the columns that depend on timing (the times and the front).
std::vector<std::vector<std::string>> withoutTimings(std::vector<std::vector<std::string>> csv) {
  std::vector<int> drop;
  for (const char* c : {"ms_build", "ms_render", "ms_total", "pareto"})
    drop.push_back(column(csv, c));
  std::sort(drop.rbegin(), drop.rend());
  for (auto& row : csv)
    for (int c : drop)
      if (c >= 0 && size_t(c) < row.size()) row.erase(row.begin() + c);
  return csv;
}

Image makeImage(int w, int h, const std::vector<std::string>& channels) {
  Image img;
  img.width = w;
  img.height = h;
  img.channels = channels;
  img.pixels.assign(size_t(w) * size_t(h) * channels.size(), 0.0f);
  return img;
}

class Sweep : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = outputDir("sweep/" +
                    std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    writeTinyScene(dir);
  }
  CliRun sweep(const std::string& extra, const std::string& out) {
    return runCli(tinySweep(dir) + " --out " + out + " " + extra);
  }
  void expectNoReport(const std::string& out) {
    for (const char* f : {"sweep.csv", "sweep.json", "report.md", "pareto.png"})
      EXPECT_FALSE(fs::exists(fs::path(out) / f)) << f;
  }
  std::string dir;
};

TEST(SweepMetrics, MatchHandComputedValuesOnAHandMadePair) {
  const std::vector<std::string> ch = {"R", "G", "B", "A", "depth", "shadow"};
  Image frame = makeImage(2, 1, ch), ref = makeImage(2, 1, ch);
  // Pixel 0: colour differences 0.1, 0, 0, 0.2; pixel 1: 0.3, 0, 0, 0. S: 0.5 vs 0.25 at
  // pixel 0; pixel 1 has no first sample in the frame, so its S is not compared.
  frame.at(0, 0, 0) = 0.6f, ref.at(0, 0, 0) = 0.5f;
  frame.at(0, 0, 3) = 1.0f, ref.at(0, 0, 3) = 0.8f;
  frame.at(1, 0, 0) = 0.0f, ref.at(1, 0, 0) = 0.3f;
  frame.at(0, 0, 4) = 1, ref.at(0, 0, 4) = 1;
  frame.at(1, 0, 4) = -1, ref.at(1, 0, 4) = 1;
  frame.at(0, 0, 5) = 0.5f, ref.at(0, 0, 5) = 0.25f;
  frame.at(1, 0, 5) = 0.0f, ref.at(1, 0, 5) = 1.0f;
  const sweep::ErrorMetrics m = sweep::measureError(frame, ref, ref);
  const double tol = 1e-7;  // float inputs
  EXPECT_NEAR(m.maxAbs, 0.3, tol);
  EXPECT_NEAR(m.meanAbs, (0.1 + 0.2 + 0.3) / 8, tol);
  EXPECT_NEAR(m.rmse, std::sqrt((0.01 + 0.04 + 0.09) / 8), tol);
  EXPECT_NEAR(m.p999, 0.3, tol);  // the nearest rank of 99.9% of 8 values is the largest
  EXPECT_EQ(m.shadowPixels, 1);
  EXPECT_NEAR(m.shadowMaxAbs, 0.25, tol);
  EXPECT_NEAR(m.shadowRmse, 0.25, tol);
  EXPECT_EQ(m.referenceColourMax, 0);  // no exact_error channel
}

TEST(SweepMetrics, PercentileIsTheNearestRank) {
  std::vector<double> v;
  for (int i = 1000; i >= 1; --i) v.push_back(i);
  EXPECT_EQ(sweep::percentile(v, 0.999), 999);
  std::vector<double> ten = {10, 9, 8, 7, 6, 5, 4, 3, 2, 1};
  EXPECT_EQ(sweep::percentile(ten, 0.999), 10);
  EXPECT_EQ(sweep::percentile(ten, 0.5), 5);
  std::vector<double> none;
  EXPECT_EQ(sweep::percentile(none, 0.999), 0);
}

TEST(SweepPareto, MarksTheFrontOfAHandMadeSet) {
  // (error, ms): a and b trade off; c is beaten by a in both; d ties a exactly (neither beats
  // the other); e is as fast as b but worse; f is the fastest of all.
  const std::vector<sweep::Cost> pts = {{0.1, 10}, {0.5, 2}, {0.2, 20},
                                        {0.1, 10}, {0.6, 2}, {0.9, 1}};
  const std::vector<bool> front = sweep::paretoFront(pts);
  EXPECT_EQ(front, std::vector<bool>({true, true, false, true, false, true}));
}

TEST(SweepCsv, QuotesAVectorValueSoEveryRowKeepsItsColumns) {
  json metrics = json::object();
  for (const char* k : {"colour_rmse", "colour_mean_abs", "colour_max_abs", "colour_p999",
                        "shadow_rmse", "shadow_mean_abs", "shadow_max_abs", "shadow_pixels",
                        "reference_colour_estimate_max", "reference_colour_estimate_mean",
                        "reference_shadow_estimate_max", "reference_shadow_estimate_mean"})
    metrics[k] = 0.5;
  json row = {{"technique", "rays-cached"},
              {"axis", "technique.shadow_volume_resolution"},
              {"value", "[64,64,32]"},
              {"exact_form", "transmittance"},
              {"colour_reference", {{"mode", "exact"}}},
              {"params", {{"technique.shadow_volume_resolution", {64, 64, 32}}}},
              {"ms_build", 1.0},
              {"ms_render", 2.0},
              {"ms_total", 3.0},
              {"metrics", metrics},
              {"pareto", true},
              {"key", "k"}};
  const std::string csv = sweep::sweepCsv(json::array({row}));
  EXPECT_NE(csv.find(",\"[64,64,32]\","), std::string::npos) << csv;
  EXPECT_NE(csv.find(",64x64x32,"), std::string::npos) << csv;
  // Outside the quotes, the row has as many commas as the header.
  const std::string header = csv.substr(0, csv.find('\n')), line = csv.substr(header.size() + 1);
  size_t commas = 0;
  bool inQuotes = false;
  for (char c : line) {
    if (c == '"') inQuotes = !inQuotes;
    if (c == ',' && !inQuotes) ++commas;
  }
  EXPECT_EQ(commas, size_t(std::count(header.begin(), header.end(), ',')));
}

TEST_F(Sweep, WritesARowPerPointWithEveryMetricAndTheOutputs) {
  const std::string out = dir + "/out";
  CliRun r = sweep("--json", out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json j = json::parse(r.output);
  ASSERT_EQ(j["rows"].size(), 2u);
  auto csv = readCsv(out + "/sweep.csv");
  ASSERT_EQ(csv.size(), 3u);  // header and two rows
  for (const char* c :
       {"technique", "render.step", "ms_build", "ms_render", "ms_total", "colour_rmse",
        "colour_mean_abs", "colour_max_abs", "colour_p999", "shadow_rmse", "shadow_max_abs",
        "reference_colour_estimate_max", "reference_shadow_estimate_max", "pareto"})
    EXPECT_GE(column(csv, c), 0) << c;
  EXPECT_EQ(csv[1][size_t(column(csv, "render.step"))], "0.5");
  EXPECT_EQ(csv[2][size_t(column(csv, "render.step"))], "1");
  for (const char* f : {"sweep.json", "report.md", "pareto.png"})
    EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
  const std::string md = readFile(out + "/report.md");
  EXPECT_NE(md.find("| technique |"), std::string::npos);
  // `none` takes no part in the front.
  for (const auto& row : j["rows"]) EXPECT_FALSE(row["pareto"].get<bool>());
}

TEST_F(Sweep, TheReportHasAStripForEachFrontPoint) {
  const std::string out = dir + "/out";
  CliRun r = runCli(tinyShadowSweep(dir) + " --json --no-plot --out " + out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json j = json::parse(r.output);
  ASSERT_EQ(j["rows"].size(), 2u);
  const std::string md = readFile(out + "/report.md");
  size_t onFront = 0;
  for (const auto& row : j["rows"])
    if (row["pareto"].get<bool>()) {
      ++onFront;
      for (const char* image : {"reference", "frame", "error"}) {
        const std::string path = row["images"][image];
        EXPECT_TRUE(fs::exists(fs::path(out) / path)) << path;
        EXPECT_NE(md.find("(" + path + ")"), std::string::npos) << path;
      }
    }
  EXPECT_GE(onFront, 1u);
}

TEST_F(Sweep, ColourErrorMatchesAnIndependentRenderAndNoneHasNoShadowError) {
  const std::string out = dir + "/out";
  CliRun r = sweep("--json --no-plot", out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json row = json::parse(r.output)["rows"][0];  // render.step 0.5, the scene's value
  // The same frame and exact reference rendered here, the RMSE summed here.
  Scene s = loadScene(dir + "/" + kTinyScene,
                      {{"render.width", "16"}, {"render.height", "16"}, {"render.step", "0.5"}});
  PreparedScene p = prepareScene(s);
  const Image discrete = renderPrepared(p, ShadowMode::Discrete);
  const Image exact = renderPrepared(p, ShadowMode::Exact);
  double sumSq = 0, maxAbs = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      for (int c = 0; c < 4; ++c) {
        const double d = double(discrete.at(x, y, c)) - double(exact.at(x, y, c));
        sumSq += d * d;
        maxAbs = std::max(maxAbs, std::abs(d));
      }
  const double rmse = std::sqrt(sumSq / (16 * 16 * 4));
  ASSERT_GT(rmse, 1e-4);  // the primary march's error: a real difference to measure
  EXPECT_NEAR(row["metrics"]["colour_rmse"].get<double>(), rmse, 1e-9 * rmse + 1e-12);
  EXPECT_NEAR(row["metrics"]["colour_max_abs"].get<double>(), maxAbs, 1e-9);
  // None's exact-shadows is its discrete frame bit for bit: S agrees at every first sample.
  EXPECT_EQ(row["metrics"]["shadow_max_abs"].get<double>(), 0.0);
  EXPECT_GT(row["metrics"]["shadow_pixels"].get<int>(), 0);
  EXPECT_GT(row["metrics"]["reference_colour_estimate_max"].get<double>(), 0.0);
}

TEST_F(Sweep, ResumeAfterADeletedRowRedoesOnlyThatPoint) {
  const std::string out = dir + "/out";
  ASSERT_EQ(sweep("--json --no-plot", out).exitCode, 0);
  std::vector<fs::path> points;
  for (const auto& e : fs::directory_iterator(out + "/points"))
    if (e.path().extension() == ".json") points.push_back(e.path());
  ASSERT_EQ(points.size(), 2u);
  std::sort(points.begin(), points.end());
  const std::string kept = readFile(points[1].string());
  fs::remove(points[0]);
  CliRun r = sweep("--json --no-plot", out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  json j = json::parse(r.output);
  EXPECT_EQ(j["jobs_run"]["points"], 1);
  EXPECT_EQ(j["jobs_run"]["references"], 0);
  EXPECT_EQ(j["rows"].size(), 2u);
  EXPECT_TRUE(fs::exists(points[0]));
  EXPECT_EQ(readFile(points[1].string()), kept);  // the finished point is not redone
}

TEST_F(Sweep, TheReferenceCacheIsReusedAndAChangedSceneInvalidatesIt) {
  const std::string out = dir + "/out";
  CliRun first = sweep("--json --no-plot", out);
  ASSERT_EQ(first.exitCode, 0) << first.output;
  // exact (one: it ignores render.step) and exact-shadows at steps 0.5 and 1.
  EXPECT_EQ(json::parse(first.output)["jobs_run"]["references"], 3);
  // The tile size changes no pixel: the references and the points are reused.
  CliRun same = sweep("--json --no-plot --set render.tile_size=8", out);
  ASSERT_EQ(same.exitCode, 0) << same.output;
  EXPECT_EQ(json::parse(same.output)["jobs_run"]["references"], 0);
  EXPECT_EQ(json::parse(same.output)["jobs_run"]["points"], 0);
  // Another light is another scene: every reference is rendered again.
  CliRun changed = sweep("--json --no-plot --set light.direction=0,1,0", out);
  ASSERT_EQ(changed.exitCode, 0) << changed.output;
  EXPECT_EQ(json::parse(changed.output)["jobs_run"]["references"], 3);
  EXPECT_EQ(json::parse(changed.output)["jobs_run"]["points"], 2);
}

TEST_F(Sweep, BadVaryKeysAndAnUnwritableFolderAreErrorsThatLeaveNoReport) {
  struct Case {
    std::string args, field;
  };
  const std::string out = dir + "/out";
  fs::create_directories(out);
  std::ofstream(dir + "/file") << "not a folder";
  for (const Case& c :
       {Case{"--vary technique.colour=1,2 --out " + out, "--vary technique.colour"},
        Case{"--vary technique.layers= --out " + out, "--vary technique.layers"},
        Case{"--vary technique.layers=1,,2 --out " + out, "--vary technique.layers"},
        Case{"--technique rays --vary technique.layers=1,2 --out " + out,
             "--vary technique.layers"},
        Case{"--out " + dir + "/file/sub", "--out"}}) {
    CliRun r = runCli("sweep " + dir + "/" + kTinyScene + " --size 16x16 --frames 1 " + c.args);
    EXPECT_EQ(r.exitCode, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.field), std::string::npos) << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
  }
  expectNoReport(out);
  EXPECT_TRUE(fs::is_empty(out));
}

// An opaque technique's colour is measured against its exact mode (one reference: exact
// ignores render.step), its S against exact-shadows at each step.
TEST_F(Sweep, TheOpaqueTechniquesColourReferenceIsTheirExactImage) {
  CliRun list = runCli(tinyShadowSweep(dir) + " --list-jobs --json --out " + dir + "/jobs");
  ASSERT_EQ(list.exitCode, 0) << list.output;
  const json jobs = json::parse(list.output);
  std::vector<std::string> references;
  for (const auto& job : jobs["jobs"])
    if (job["kind"] == "reference") references.push_back(job["describe"]);
  EXPECT_EQ(references,
            std::vector<std::string>({"reference opaque exact",
                                      "reference opaque exact-shadows render.step=0.5",
                                      "reference opaque exact-shadows render.step=1.0"}));
}

// Pre-integration is an axis of every default grid with a step, crossed with the step so the
// front shows the step each classification needs; exact mode ignores both (one reference).
TEST_F(Sweep, ThePreintegrationAxisIsCrossedWithTheStepOnTheDefaultGrid) {
  CliRun list =
      runCli("sweep " + dir + "/" + kTinyScene +
             " --technique none --size 16x16 --frames 1 --list-jobs --json --out " + dir + "/jobs");
  ASSERT_EQ(list.exitCode, 0) << list.output;
  const json jobs = json::parse(list.output);
  std::vector<std::string> points, exact;
  for (const auto& job : jobs["jobs"]) {
    const std::string d = job["describe"];
    if (job["kind"] == "point") points.push_back(d);
    if (d.find(" exact-shadows") == std::string::npos && job["kind"] == "reference")
      exact.push_back(d);
  }
  // The scene is post-classified at step 0.5: its base point, the steps, the other
  // classification at the scene's step, then at the other steps.
  EXPECT_EQ(points, std::vector<std::string>(
                        {"none (scene values)", "none render.step=0.25", "none render.step=1",
                         "none transfer_function.preintegrated=true",
                         "none render.step+transfer_function.preintegrated=0.25+true",
                         "none render.step+transfer_function.preintegrated=1+true"}));
  EXPECT_EQ(exact, std::vector<std::string>({"reference none exact"}));
}

TEST_F(Sweep, APreintegratedPointRendersDifferentlyFromItsPostClassifiedTwin) {
  const std::string out = dir + "/out";
  CliRun r = runCli("sweep " + dir + "/" + kTinyScene +
                    " --technique none --vary render.step=1 --vary "
                    "transfer_function.preintegrated=false,true --size 16x16 --frames 1 --json "
                    "--no-plot --out " +
                    out);
  ASSERT_EQ(r.exitCode, 0) << r.output;
  // The scene's point (step 0.5, post-classified) and its classification axis come too.
  const json j = json::parse(r.output);
  json post, pre;
  for (const auto& row : j["rows"])
    if (row["params"]["render.step"] == 1.0)
      (row["params"]["transfer_function.preintegrated"] == true ? pre : post) = row;
  ASSERT_FALSE(pre.is_null());
  ASSERT_FALSE(post.is_null());
  EXPECT_EQ(pre["colour_reference"]["key"], post["colour_reference"]["key"]);
  // The frames themselves differ, not only their names.
  const Image a = readImage(out + "/" + post["images"]["frame"].get<std::string>());
  const Image b = readImage(out + "/" + pre["images"]["frame"].get<std::string>());
  double largest = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i)
    largest = std::max(largest, double(std::abs(a.pixels[i] - b.pixels[i])));
  EXPECT_GT(largest, 1e-3);
  EXPECT_NE(pre["metrics"]["colour_rmse"], post["metrics"]["colour_rmse"]);
  // One exact reference serves both: the flag changes no pixel of exact mode.
  const auto load = [&](const char* flag) {
    return prepareScene(
        loadScene(dir + "/" + kTinyScene, {{"render.width", "16"},
                                           {"render.height", "16"},
                                           {"transfer_function.preintegrated", flag}}));
  };
  EXPECT_TRUE(imagesIdentical(renderPrepared(load("true"), ShadowMode::Exact),
                              renderPrepared(load("false"), ShadowMode::Exact),
                              "sweep_exact_preintegrated"));
}

TEST_F(Sweep, JobsOneByOneAndMergeGiveTheRowsOfOneRun) {
  const std::string whole = dir + "/whole", jobs = dir + "/jobs";
  ASSERT_EQ(sweep("--no-plot", whole).exitCode, 0);
  CliRun list = sweep("--list-jobs --json", jobs);
  ASSERT_EQ(list.exitCode, 0) << list.output;
  const size_t n = json::parse(list.output)["jobs"].size();
  EXPECT_EQ(n, 5u);  // 3 references, 2 points
  // A merge before the points are there names the missing one and writes nothing.
  CliRun early = sweep("--merge --no-plot", jobs);
  EXPECT_EQ(early.exitCode, 1) << early.output;
  expectNoReport(jobs);
  // The points alone: each renders the references it lacks (and a later reference job would
  // find them done).
  for (size_t i = 3; i < n; ++i) ASSERT_EQ(sweep("--job " + std::to_string(i), jobs).exitCode, 0);
  ASSERT_EQ(sweep("--merge --no-plot", jobs).exitCode, 0);
  EXPECT_EQ(withoutTimings(readCsv(jobs + "/sweep.csv")),
            withoutTimings(readCsv(whole + "/sweep.csv")));
  EXPECT_EQ(sweep("--job " + std::to_string(n), jobs).exitCode, 1);  // past the last
}

#ifdef VOLSHADOW_MPIEXEC
TEST_F(Sweep, AnMpiRunOnTwoRanksGivesTheRowsOfOneProcess) {
  const std::string whole = dir + "/whole", mpi = dir + "/mpi";
  ASSERT_EQ(sweep("--no-plot", whole).exitCode, 0);
  // Under the sanitizer pass the ranks skip LeakSanitizer: OpenMPI's MCA plugins are unloaded at
  // exit and leave leak reports with unknown modules that no suppression can match (the sweep's
  // own paths are leak-checked by the single-process tests above).
  const std::string cmd =
      "ASAN_OPTIONS=\"$ASAN_OPTIONS:detect_leaks=0\" " + std::string(VOLSHADOW_MPIEXEC) +
      " --allow-run-as-root --oversubscribe -np 2 " + VOLSHADOW_CLI + " " + tinySweep(dir) +
      " --no-plot --out " + mpi + " > " + dir + "/mpi.log 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << readFile(dir + "/mpi.log");
  EXPECT_EQ(withoutTimings(readCsv(mpi + "/sweep.csv")),
            withoutTimings(readCsv(whole + "/sweep.csv")));
}
#endif

}  // namespace
}  // namespace vs::test
