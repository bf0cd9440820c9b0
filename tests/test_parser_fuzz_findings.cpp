// What the parsers' fuzzing work found (tests/fuzz/, tools/fuzz), each pinned with a minimal input:
// bad input ends in an InputError naming the file and the field, never in another exception, a
// hang or an allocation the input does not pay for.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "base/error.h"
#include "mesh/mesh.h"
#include "scene/scene.h"
#include "volume/volume.h"

namespace vs {
namespace {
namespace fs = std::filesystem;

// A fresh, empty directory per test.
fs::path findingDir(const std::string& name) {
  const fs::path dir = fs::path(VOLSHADOW_TEST_OUTPUT_DIR) / "fuzz_findings" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void writeBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

std::string gzipBytes(const std::string& in) {
  constexpr int kGzipWindowBits = 15 + 16;
  constexpr int kDefaultMemLevel = 8;
  z_stream zs{};
  EXPECT_EQ(deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, kGzipWindowBits, kDefaultMemLevel,
                         Z_DEFAULT_STRATEGY),
            Z_OK);
  std::string out(deflateBound(&zs, uLong(in.size())), '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  zs.avail_in = uInt(in.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&zs, Z_FINISH), Z_STREAM_END);
  out.resize(zs.total_out);
  deflateEnd(&zs);
  return out;
}

// The process's peak resident memory so far, bytes (Linux reports ru_maxrss in KiB).
uint64_t peakResidentBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return uint64_t(usage.ru_maxrss) * 1024;
}

// `fn` must throw an InputError with this field whose message contains `detail`.
template <typename F>
void expectInputError(F&& fn, const std::string& field, const std::string& detail) {
  try {
    fn();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(std::string(e.what()).find(detail), std::string::npos) << e.what();
  }
}

// ---- NRRD --------------------------------------------------------------------------------------

// Found reviewing what fuzz_nrrd reaches: `sizes` alone made the gzip reader allocate (and zero)
// the whole claimed volume before inflating a byte, 1 GiB for a 90-byte file claiming 1024^3.
// 512^3 here, so the claim stays under any machine's memory budget (memory_budget.h, checked
// first) and it is the gzip reader's own bound that refuses it.
TEST(VolumeErrors, NrrdGzipSizesBeyondWhatTheBodyCanHoldAllocateNothing) {
  const fs::path dir = findingDir("nrrd_gzip_bomb");
  const fs::path path = dir / "bomb.nrrd";
  writeBytes(path, "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 512 512 512\nencoding: gzip\n\n" +
                       gzipBytes("tiny"));
  // What the claim would cost if allocated; a quarter of it is far above this test's own needs.
  constexpr uint64_t kClaimedBytes = uint64_t(1) << 27;
  const uint64_t before = peakResidentBytes();
  expectInputError([&] { readNrrd(path.string()); }, "sizes", "cannot hold sizes 512x512x512");
  EXPECT_LT(peakResidentBytes() - before, kClaimedBytes / 4);
}

// The output buffer grows as data arrives: a body past its first 16 MiB still decodes to the
// exact voxels.
TEST(VolumeRoundTrip, NrrdGzipBodyPastTheFirstOutputBufferDecodesExactly) {
  const fs::path dir = findingDir("nrrd_gzip_growth");
  RawGrid grid;
  grid.dims = {256, 256, 272};  // 17.8 MB of uint8: the buffer grows once past 16 MiB
  grid.type = VoxelType::UInt8;
  grid.values.resize(size_t(grid.dims.x) * grid.dims.y * grid.dims.z);
  for (size_t i = 0; i < grid.values.size(); ++i) grid.values[i] = float((i * 7 + i / 4099) % 256);
  const std::string path = (dir / "big.nrrd").string();
  writeNrrd(path, grid, true);
  const RawGrid back = readNrrd(path);
  EXPECT_EQ(back.dims, grid.dims);
  EXPECT_TRUE(back.values == grid.values);
}

// ---- default window ---------------------------------------------------------------------------

// Found reviewing what fuzz_raw_name checks: a constant float volume of 1e20 loaded, then its
// default window [1e20, 1e20 + 1] rounded to an empty one that applyWindow refused, naming no file.
TEST(VolumeWindow, ConstantDataOfAnyMagnitudeGetsAWindowThatMapsItToZero) {
  for (float value : {1e20f, -1e20f, 3.4e38f, -3.4e38f, 9007199254740992.0f, 4.0f, 0.0f}) {
    RawGrid g;
    g.dims = {2, 1, 1};
    g.type = VoxelType::Float32;
    g.values = {value, value};
    const glm::dvec2 w = defaultWindow(g);
    EXPECT_LT(w.x, w.y) << value;
    const Volume v = applyWindow(g, w);
    EXPECT_EQ(v.intensity, (std::vector<float>{0.0f, 0.0f})) << value;
  }
}

// ---- PLY pre-check ----------------------------------------------------------------------------

const std::string kTriangleHeader =
    "ply\nformat {} 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 2\nproperty list uchar {} vertex_indices\nend_header\n";

std::string plyHeader(const std::string& format, const std::string& indexType) {
  std::string h = kTriangleHeader;
  h.replace(h.find("{}"), 2, format);
  h.replace(h.find("{}"), 2, indexType);
  return h;
}

template <typename T>
std::string bytesOf(const T& v) {
  return std::string(reinterpret_cast<const char*>(&v), sizeof v);  // little-endian host
}

// The three vertices of a triangle, binary float32.
std::string binaryTriangleVertices() {
  std::string out;
  for (float c : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) out += bytesOf(c);
  return out;
}

void expectPlyRefused(const fs::path& path, const std::string& text, const std::string& detail) {
  writeBytes(path, text);
  MeshDesc m;
  m.file = path.string();
  expectInputError([&] { loadMeshes({m}, "scene.json"); }, "meshes[0].file", detail);
}

// Found by fuzz_ply in its first 120 executions (one byte inserted into a binary triangle): a
// face with an empty index list reached assimp, whose triangulation asserts and aborts the
// process ("numOut != pMesh->mNumFaces").
TEST(MeshFiles, PlyFaceWithoutVertexIndicesIsRefusedBeforeAssimp) {
  const fs::path dir = findingDir("ply_empty_face");
  const std::string ascii = plyHeader("ascii", "int") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0\n";
  expectPlyRefused(dir / "ascii.ply", ascii, "face 1 has no vertex indices");
  const std::string binary = plyHeader("binary_little_endian", "uint") + binaryTriangleVertices() +
                             char(3) + bytesOf(uint32_t(0)) + bytesOf(uint32_t(1)) +
                             bytesOf(uint32_t(2)) + char(0);
  expectPlyRefused(dir / "binary.ply", binary, "face 1 has no vertex indices");
}

// Beside it: a NaN index (a float index list, or "nan" in ASCII) compared false against both
// bounds of the index check and reached assimp, which converts it to an integer.
TEST(MeshFiles, PlyNanFaceIndexIsRefusedBeforeAssimp) {
  const fs::path dir = findingDir("ply_nan_index");
  const std::string ascii = plyHeader("ascii", "int") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 nan\n";
  expectPlyRefused(dir / "ascii.ply", ascii, "face 1 indexes past the 3 vertices");
  std::string binary = plyHeader("binary_little_endian", "float") + binaryTriangleVertices();
  binary += char(3) + bytesOf(0.f) + bytesOf(1.f) + bytesOf(2.f);
  binary += char(3) + bytesOf(0.f) + bytesOf(1.f) + bytesOf(std::nanf(""));
  expectPlyRefused(dir / "binary.ply", binary, "face 1 indexes past the 3 vertices");
}

// Found by fuzz_ply after 33k executions (minimized by hand): "end_header\v" ended the header
// for the pre-check, whose stream splits words at '\v', but not for assimp, which then read
// for ever (the test hung before the fix).
TEST(MeshFiles, PlyHeaderControlCharactersAreRefusedBeforeAssimp) {
  const fs::path dir = findingDir("ply_header_control");
  const std::string header = plyHeader("ascii", "int");
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n";
  std::string vt = header;
  vt.replace(vt.find("end_header\n"), 11, "end_header\v\n");
  expectPlyRefused(dir / "vt.ply", vt + body, "a control character in header line 9");
  std::string nul = header;
  nul.replace(nul.find("element face"), 0, std::string("comment \0\n", 10));
  expectPlyRefused(dir / "nul.ply", nul + body, "a control character in header line 7");
  // Tabs and CRLF line ends stay accepted.
  std::string tabs = header;
  tabs.replace(tabs.find("property float y"), 16, "property\tfloat\ty\r");
  writeBytes(dir / "tabs.ply", tabs + body);
  MeshDesc m;
  m.file = (dir / "tabs.ply").string();
  EXPECT_EQ(loadMeshes({m}, "scene.json").at(0).triangles.size(), 2u);
}

// Found probing what the pre-check and assimp read differently, after fuzz_ply's "end_header\v":
// the pre-check read ASCII values as one stream of words, assimp reads a row a line and aborts
// ("numOut != pMesh->mNumFaces") on rows spread over one line or split at a form feed.
TEST(MeshFiles, PlyAsciiRowsMustBeOneLineEachAsAssimpReadsThem) {
  const fs::path dir = findingDir("ply_ascii_rows");
  const std::string header = plyHeader("ascii", "int");
  expectPlyRefused(dir / "one_line.ply", header + "0 0 0 1 0 0 0 1 0 3 0 1 2 3 0 1 2\n",
                   "row 0 of element 'vertex' has 17 values, its properties take 3");
  expectPlyRefused(dir / "form_feed.ply", header + "0 0 0\n1 0 0\n0 1\f0\n3 0 1 2\n3 0 1 2\n",
                   "a control character in the data");
  expectPlyRefused(dir / "split_row.ply", header + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n2\n3 0 1 2\n",
                   "a row ends before its last property");
  // Blank lines between rows, tabs between values and CRLF line ends are fine.
  writeBytes(dir / "blank.ply", header + "0 0 0\n\n1\t0 0\r\n0 1 0\n3 0 1 2\n\n3 0 1 2\n");
  MeshDesc m;
  m.file = (dir / "blank.ply").string();
  EXPECT_EQ(loadMeshes({m}, "scene.json").at(0).triangles.size(), 2u);
}

// Found by fuzz_ply after the fixes above, in its first minute: assimp read the digit-led
// element name of "element 5555...5vertex 3" as the element's count and allocated 92 GB (the
// pre-check had read a name and the count 3); after 139k more executions, a count running into
// the next word hung it. Element and property lines are exactly their words, names do not
// start with a digit and counts are plain digits ("1e3" is 1 for assimp).
TEST(MeshFiles, PlyElementAndPropertyLinesAreReadAsAssimpReadsThem) {
  const fs::path dir = findingDir("ply_header_words");
  const std::string header = plyHeader("binary_big_endian", "uint");
  const auto with = [&](const std::string& from, const std::string& to) {
    std::string h = header;
    h.replace(h.find(from), from.size(), to);
    return h + std::string(64, '\0');
  };
  const std::string digitName = "element 5555555555555555555555555555vertex 3";
  expectPlyRefused(dir / "digit_name.ply", with("element vertex 3", digitName),
                   "bad element line '" + digitName + "'");
  expectPlyRefused(dir / "exponent.ply", with("element vertex 3", "element vertex 3e0"),
                   "bad element line 'element vertex 3e0'");
  expectPlyRefused(dir / "count_word.ply", with("element vertex 3", "element vertex 3\xf6property"),
                   "bad element line");
  expectPlyRefused(dir / "extra.ply", with("element face 2", "element face 2 face 1"),
                   "bad element line 'element face 2 face 1'");
  expectPlyRefused(dir / "too_many.ply", with("element face 2", "element face 100000001"),
                   "bad element line 'element face 100000001'");
  expectPlyRefused(dir / "property.ply", with("property float y", "property float y z"),
                   "bad property line 'property float y z'");
  expectPlyRefused(dir / "property_digit.ply", with("property float y", "property float 9y"),
                   "bad property line 'property float 9y'");
}

// Found by fuzz_ply after the fixes above (16k executions): with two format lines the pre-check
// walked the data by the last one, assimp by another, and assimp leaked the mesh it built.
TEST(MeshFiles, PlySecondFormatLineIsRefusedBeforeAssimp) {
  const fs::path dir = findingDir("ply_two_formats");
  std::string text = plyHeader("binary_big_endian", "uint");
  text.insert(text.find("format"), "format ascii 1.0\n");
  expectPlyRefused(dir / "two.ply", text + std::string(64, '\0'), "a second format line");
}

// ---- scene and --set ---------------------------------------------------------------------------

// Found reviewing what fuzz_scene reaches: a mesh path longer than the system allows made the
// existence check throw std::filesystem::filesystem_error (exit 3, an internal error) instead of
// naming the field.
TEST(SceneParsing, AMeshPathTheSystemCannotStatNamesTheField) {
  const std::string longName(300, 'a');
  nlohmann::json doc = {{"volume", {{"builtin", "synthetic"}}},
                        {"meshes", {{{"file", longName + ".obj"}}}}};
  expectInputError([&] { parseScene(doc, "scene.json"); }, "meshes[0].file", "File name too long");
}

// Found reviewing what fuzz_scene reaches: a --set value that is not UTF-8 was kept as a string the
// scene could not print (`volshadow info` threw nlohmann's type_error 316, exit 3).
TEST(SceneParsing, OverridesThatAreNotUtf8AreErrorsNamingTheKey) {
  const fs::path dir = findingDir("override_utf8");
  const fs::path scene = dir / "scene.json";
  writeBytes(scene, R"({"volume": {"file": "v_2x2x2_uint8.raw"}})");
  expectInputError(
      [&] {
        loadScene(scene.string(), {{"volume.grid", "a\xff"}});
      },
      "--set volume.grid", "not valid UTF-8");
  expectInputError(
      [&] {
        loadScene(scene.string(), {{"volume.\xc3", "x"}});
      },
      "--set volume.\xc3", "not valid UTF-8");
  // Multi-byte UTF-8 is fine, and prints back.
  const Scene s = loadScene(scene.string(), {{"volume.grid", "d\xc3\xa9nsit\xc3\xa9"}});
  EXPECT_EQ(s.volume.source.grid, "d\xc3\xa9nsit\xc3\xa9");
  EXPECT_NE(sceneToJson(s).dump().find("d\xc3\xa9nsit\xc3\xa9"), std::string::npos);
}

}  // namespace
}  // namespace vs
