// The scene model: defaults, overrides, and a clear error naming file and field for bad input.
#include <fstream>

#include "base/error.h"
#include "test_util.h"

namespace vs::test {
namespace {

using nlohmann::json;

json minimal() { return {{"volume", {{"builtin", "synthetic"}}}}; }

// Expects parseScene to throw InputError whose message names `field`.
void expectFieldError(const json& doc, const std::string& field, const std::string& also = "") {
  try {
    parseScene(doc, "scene.json");
    ADD_FAILURE() << "no error for " << doc.dump();
  } catch (const InputError& e) {
    std::string what = e.what();
    EXPECT_EQ(e.file(), "scene.json");
    EXPECT_EQ(e.field(), field) << what;
    EXPECT_NE(what.find("scene.json: " + field), std::string::npos) << what;
    if (!also.empty()) {
      EXPECT_NE(what.find(also), std::string::npos) << what;
    }
  }
}

TEST(SceneParsing, EveryValueHasADefault) {
  Scene s = parseScene(minimal(), "scene.json");
  EXPECT_EQ(s.render.width, 512);
  EXPECT_EQ(s.render.stepVoxels, 0.5);
  EXPECT_EQ(s.render.terminationOpacity, 0.99);
  EXPECT_EQ(s.transfer.tableSize, 256);
  EXPECT_EQ(s.camera.type, "perspective");
  EXPECT_EQ(s.light.type, "directional");
  EXPECT_NEAR(glm::length(s.light.direction), 1.0, 1e-12);
  EXPECT_EQ(s.technique.name, "none");
  EXPECT_TRUE(s.meshes.empty());
  // The resolved scene round-trips through its JSON form.
  json j = sceneToJson(s);
  EXPECT_EQ(j["render"]["width"], 512);
  EXPECT_EQ(j["shading"]["shininess"], 32.0);
}

TEST(SceneParsing, OverridesSetAnyValue) {
  Scene s = loadScene("builtin:synthetic", {parseOverride("render.width=256"),
                                            parseOverride("light.direction=0.5,0.8,0.3"),
                                            parseOverride("camera.type=orthographic"),
                                            parseOverride("render.empty_space_skipping=false")});
  EXPECT_EQ(s.render.width, 256);
  EXPECT_NEAR(s.light.direction.y, 0.8 / std::sqrt(0.25 + 0.64 + 0.09), 1e-12);
  EXPECT_EQ(s.camera.type, "orthographic");
  EXPECT_FALSE(s.render.emptySpaceSkipping);
}

TEST(SceneParsing, ATransferFunctionWithoutKeysKeepsTheDefaultKeys) {
  // `--set transfer_function.preintegrated=true` on a scene that names no transfer function.
  json d = minimal();
  d["transfer_function"] = {{"preintegrated", true}};
  const Scene s = parseScene(d, "scene.json");
  const Scene plain = parseScene(minimal(), "scene.json");
  EXPECT_TRUE(s.transfer.preintegrated);
  ASSERT_EQ(s.transfer.keys.size(), plain.transfer.keys.size());
  for (size_t i = 0; i < s.transfer.keys.size(); ++i) {
    EXPECT_EQ(s.transfer.keys[i].intensity, plain.transfer.keys[i].intensity);
    EXPECT_EQ(s.transfer.keys[i].rgba, plain.transfer.keys[i].rgba);
  }
  // Its other keys are still read strictly.
  d["transfer_function"]["colour"] = 1;
  expectFieldError(d, "transfer_function.colour", "");
}

TEST(SceneParsing, BadOverridesNameTheField) {
  EXPECT_THROW(parseOverride("render.width"), InputError);
  try {
    loadScene("builtin:synthetic", {parseOverride("render.width=abc")});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "render.width");
  }
  try {
    loadScene("builtin:synthetic", {parseOverride("render.width.x=3")});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("render.width.x"), std::string::npos);
  }
}

TEST(SceneParsing, UnknownKeysAreErrors) {
  json d = minimal();
  d["render"] = {{"widht", 3}};
  expectFieldError(d, "render.widht", "unknown key");
  d = minimal();
  d["colour"] = 1;
  expectFieldError(d, "colour", "unknown key");
}

TEST(SceneParsing, WrongTypesAreErrors) {
  json d = minimal();
  d["render"] = {{"width", "wide"}};
  expectFieldError(d, "render.width", "expected an integer");
  d = minimal();
  d["light"] = {{"direction", {1, 2}}};
  expectFieldError(d, "light.direction", "array of 3");
  d = minimal();
  d["shading"] = {{"enabled", 1}};
  expectFieldError(d, "shading.enabled", "true or false");
  d = minimal();
  d["camera"] = "front";
  expectFieldError(d, "camera", "expected an object");
}

TEST(SceneParsing, AnUnknownShadingModelOrAnAnisotropyOutsideTheOpenIntervalIsAnError) {
  json d = minimal();
  d["shading"] = {{"model", "lambert"}};
  expectFieldError(d, "shading.model", "not one of");
  for (double g : {1.0, -1.0, 1.5}) {
    d = minimal();
    d["shading"] = {{"model", "single-scattering"}, {"anisotropy", g}};
    expectFieldError(d, "shading.anisotropy", "out of range");
  }
  d = minimal();
  d["shading"] = {{"model", "single-scattering"}, {"anisotropy", -0.5}};
  Scene s = parseScene(d, "scene.json");
  EXPECT_EQ(s.shading.model, "single-scattering");
  EXPECT_EQ(s.shading.anisotropy, -0.5);
  EXPECT_EQ(parseScene(minimal(), "scene.json").shading.model, "phong");  // the default
}

TEST(SceneParsing, ABuiltinsOwnTechniqueKeysGiveWayToAnotherTechniqueButAnOverridesDoNot) {
  // cloud's defaults carry tau and resolution for its deep shadow map; none takes neither.
  EXPECT_EQ(loadScene("builtin:cloud", {{"technique.name", "\"none\""}}).technique.name, "none");
  EXPECT_EQ(loadScene("builtin:cloud").technique.tau, 0.05);
  try {
    loadScene("builtin:cloud", {{"technique.name", "\"none\""}, {"technique.tau", "0.2"}});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "technique.tau");
  }
}

TEST(SceneParsing, OutOfRangeValuesAreErrors) {
  json d = minimal();
  d["render"] = {{"width", 0}};
  expectFieldError(d, "render.width", "out of range");
  d["render"] = {{"width", 100000}};
  expectFieldError(d, "render.width", "out of range");
  d["render"] = {{"width", 16384}, {"height", 16384}};
  expectFieldError(d, "render.width", "2^26");
  d["render"] = {{"step", 0}};
  expectFieldError(d, "render.step", "out of range");
  d["render"] = {{"termination_opacity", 0}};
  expectFieldError(d, "render.termination_opacity");
  d = minimal();
  d["camera"] = {{"fov", 180}};
  expectFieldError(d, "camera.fov");
  d = minimal();
  d["light"] = {{"direction", {0, 0, 0}}};
  expectFieldError(d, "light.direction", "zero vector");
  d = minimal();
  d["volume"]["window"] = {1, 0};
  expectFieldError(d, "volume.window");
  d = minimal();
  d["volume"]["spacing"] = {1, 0, 1};
  expectFieldError(d, "volume.spacing");
  d = minimal();
  d["transfer_function"] = {{"keys", {{0.5, 1, 1, 1, 1}, {0.2, 1, 1, 1, 1}}}};
  expectFieldError(d, "transfer_function.keys[1]", "sorted");
  d["transfer_function"] = {{"keys", {{0.5, 1, 1, 1, 2}}}};
  expectFieldError(d, "transfer_function.keys[0]", "[0, 1]");
}

TEST(SceneParsing, AShadowCutoffIsATransmittanceFeelersAndNotTheSweeps) {
  json d = minimal();
  d["technique"] = {{"name", "rays"}, {"shadow_cutoff", 1.5}};
  expectFieldError(d, "technique.shadow_cutoff", "out of range");
  d["technique"] = {{"name", "rays-cached"}, {"build", "sweep"}, {"shadow_cutoff", 0.04}};
  expectFieldError(d, "technique.shadow_cutoff", "sweep");
  d["technique"] = {{"name", "rays-opaque"}, {"shadow_cutoff", 0.04}};
  expectFieldError(d, "technique.shadow_cutoff", "unknown key");
  d["technique"] = {{"name", "rays-cached"}, {"shadow_cutoff", 0.04}};
  EXPECT_EQ(parseScene(d, "scene.json").technique.shadowCutoff, 0.04);
  EXPECT_EQ(parseScene(minimal(), "scene.json").technique.shadowCutoff, 0.0);  // the default
}

TEST(SceneParsing, VolumeNeedsExactlyOneSource) {
  expectFieldError(json{{"render", json::object()}}, "volume", "missing");
  expectFieldError(json{{"volume", {{"builtin", "synthetic"}, {"file", "a.raw"}}}}, "volume",
                   "exactly one");
  expectFieldError(json{{"volume", {{"builtin", "teapot"}}}}, "volume.builtin", "teapot");
  expectFieldError(json{{"volume", {{"file", "a.raw"}, {"type", "int64"}}}}, "volume.type");
}

TEST(SceneParsing, MeshesAreParsedAndValidated) {
  json d = minimal();
  d["meshes"] = {{{"builtin", "torus"}, {"color", {1, 0, 0}}, {"scale", 2.0}}};
  Scene s = parseScene(d, "scene.json");
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0].scale, glm::dvec3(2.0));
  d["meshes"] = {{{"builtin", "teapot"}}};
  expectFieldError(d, "meshes[0].builtin");
  d["meshes"] = {{{"file", "missing.obj"}}};
  EXPECT_THROW(parseScene(d, "scene.json"), InputError);
  d["meshes"] = {{{"file", "model.stl"}}};
  expectFieldError(d, "meshes[0].file", ".obj or .ply");
}

TEST(SceneParsing, UnknownTechniqueIsAnError) {
  json d = minimal();
  d["technique"] = {{"name", "ambient-occlusion"}};
  expectFieldError(d, "technique.name", "not one of");
  d["technique"] = {{"name", "none"}, {"tau", 0.3}};
  expectFieldError(d, "technique.tau");
}

TEST(SceneParsing, MalformedAndMissingFilesNameTheFile) {
  std::string dir = outputDir("scene_parsing");
  std::string bad = dir + "/malformed.json";
  std::ofstream(bad) << "{ \"volume\": { \"builtin\": \"synthetic\" ";
  try {
    loadScene(bad);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), bad);
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos);
  }
  try {
    loadScene(dir + "/absent.json");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not found"), std::string::npos);
  }
}

// Expects parseJsonStrict(text) to throw InputError naming `field` and containing `detail`.
void expectStrictError(const std::string& text, const std::string& field,
                       const std::string& detail) {
  try {
    parseJsonStrict(text, "s.json");
    ADD_FAILURE() << "no error for " << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "s.json") << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(detail), std::string::npos) << e.what();
  }
}

TEST(SceneParsing, StrictJsonRejectsDuplicateKeysAtAnyDepth) {
  expectStrictError(R"({"volume": 1, "volume": 2})", "volume", "duplicate key");
  expectStrictError(R"({"render": {"width": 8, "height": 8, "width": 9}})", "render.width",
                    "duplicate key");
  expectStrictError(R"({"meshes": [{"a": 1}, {"b": {"c": 1, "c": 2}}]})", "meshes[1].b.c",
                    "duplicate key");
  // The same key in sibling objects is not a duplicate.
  EXPECT_NO_THROW(
      parseJsonStrict(R"({"a": {"x": 1}, "b": {"x": 1}, "c": [{"x": 1}, {"x": 2}]})", "s.json"));
}

TEST(SceneParsing, StrictJsonNamesTheFieldOfAnOverflowingNumber) {
  expectStrictError(R"({"render": {"width": 1e999}})", "render.width", "1e999");
  expectStrictError(R"({"light": {"direction": [0.5, -1e400, 1]}})", "light.direction[1]",
                    "out of the range of a double");
  expectStrictError(R"({"a": [[1, 2], [3, 1e999]]})", "a[1][1]", "1e999");
  expectStrictError("1e999", "", "1e999");
  // The largest double and the smallest denormal still parse; underflow is 0, not an error.
  EXPECT_EQ(parseJsonStrict("[1.7976931348623157e308]", "s.json")[0].get<double>(),
            1.7976931348623157e308);
  EXPECT_EQ(parseJsonStrict("[1e-999]", "s.json")[0].get<double>(), 0.0);
}

TEST(SceneParsing, StrictJsonKeepsMalformedTextAMalformedJsonError) {
  expectStrictError(R"({"a": 1,, })", "", "malformed JSON");
  const json j = parseJsonStrict(R"({"a": [1, {"b": null}], "c": "d"})", "s.json");
  EXPECT_EQ(j, json::parse(R"({"a": [1, {"b": null}], "c": "d"})"));
}

TEST(SceneParsing, RangeMessagesAgreeWithTheCheck) {
  // Zero and a negative value get the same range, which excludes zero.
  for (const auto& [bad, shown] : {std::pair{0.0, "0"}, std::pair{-1.0, "-1"}}) {
    json doc = minimal();
    doc["volume"]["spacing"] = {1, bad, 1};
    expectFieldError(doc, "volume.spacing",
                     std::string("element 1 = ") + shown + " is out of range (0, 1e+30]");
    doc = minimal();
    doc["meshes"] = {{{"builtin", "box"}, {"scale", {bad, 1, 1}}}};
    expectFieldError(doc, "meshes[0].scale", "is out of range (0, 1e+30]");
  }
  json doc = minimal();
  doc["volume"] = {{"file", "v.raw"}, {"dims", {0, 4, 4}}};
  expectFieldError(doc, "volume.dims", "element 0 = 0 is out of range [1, 16384]");
}

TEST(SceneParsing, ADirectoryIsNotAScene) {
  std::string dir = outputDir("scene_directory");
  try {
    loadScene(dir);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), dir);
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
}

TEST(SceneParsing, FilePathsAreRelativeToTheSceneFile) {
  std::string dir = outputDir("scene_relative");
  std::ofstream(dir + "/s.json") << R"({"volume": {"file": "data/v_2x2x2_uint8.raw"}})";
  Scene s = loadScene(dir + "/s.json");
  EXPECT_EQ(s.volume.source.file, dir + "/data/v_2x2x2_uint8.raw");
}

}  // namespace
}  // namespace vs::test
