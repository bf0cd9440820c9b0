// Volume loaders and writers: every format round-trips values, dims and spacing, and every kind
// of bad input becomes an InputError that names the file and the field at fault.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "base/error.h"
#include "volume/volume.h"

namespace {
namespace fs = std::filesystem;
using vs::InputError;
using vs::ivec3;
using vs::RawGrid;
using vs::VoxelType;

// A fresh, empty directory per test.
fs::path testDir(const std::string& name) {
  const fs::path dir = fs::path(VOLSHADOW_TEST_OUTPUT_DIR) / "volume_io" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A gradient whose x == 0 and x == max planes are 0, so the non-zero voxels cover less than the
// box (which a VDB's active bounding box alone would lose).
RawGrid makeGrid(VoxelType type, ivec3 dims = {7, 5, 3}, glm::dvec3 spacing = {0.5, 1.25, 2.0}) {
  RawGrid g;
  g.dims = dims;
  g.spacing = spacing;
  g.type = type;
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x) {
        const float base = float(x + 10 * y + 40 * z);  // at most 126 for 7x5x3
        float v = base;
        if (type == VoxelType::UInt16) v = base * 500.0f;
        if (type == VoxelType::Float32) v = base * 0.37f - 5.0f;
        if (x == 0 || x == dims.x - 1) v = 0.0f;
        g.values.push_back(v);
      }
  return g;
}

void expectSameGrid(const RawGrid& expected, const RawGrid& actual, bool spacing = true) {
  EXPECT_EQ(expected.dims, actual.dims);
  EXPECT_EQ(expected.type, actual.type);
  ASSERT_EQ(expected.values.size(), actual.values.size());
  for (size_t i = 0; i < expected.values.size(); ++i)
    ASSERT_EQ(expected.values[i], actual.values[i]) << "voxel " << i;
  if (spacing) {
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(expected.spacing[a], actual.spacing[a], 1e-12);
    EXPECT_TRUE(actual.spacingFromFile);
  }
}

void writeText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string readText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void expectInputError(const std::function<void()>& fn, const std::string& file,
                      const std::string& field, const std::string& detail) {
  try {
    fn();
    ADD_FAILURE() << "no InputError thrown";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << "file '" << file << "' not in: " << what;
    EXPECT_NE(what.find(field), std::string::npos) << "field '" << field << "' not in: " << what;
    EXPECT_NE(what.find(detail), std::string::npos) << "'" << detail << "' not in: " << what;
    EXPECT_EQ(e.field(), field) << what;
  }
}

// The statement must throw InputError whose what() names `file` and `field` (and `detail`).
#define EXPECT_INPUT_ERROR(stmt, file, field, detail)                   \
  do {                                                                  \
    SCOPED_TRACE(#stmt);                                                \
    expectInputError([&] { (void)(stmt); }, (file), (field), (detail)); \
  } while (0)

vs::VolumeSource sourceFor(const fs::path& path) {
  vs::VolumeSource src;
  src.file = path.string();
  src.sceneFile = "scene.json";
  return src;
}

// ---- voxel types, dims, windowing -------------------------------------------------------------

TEST(VolumeTypes, NamesParseAndSizes) {
  for (VoxelType t : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Float32})
    EXPECT_EQ(vs::parseVoxelType(vs::voxelTypeName(t)), t);
  EXPECT_EQ(vs::voxelTypeBytes(VoxelType::UInt8), 1u);
  EXPECT_EQ(vs::voxelTypeBytes(VoxelType::UInt16), 2u);
  EXPECT_EQ(vs::voxelTypeBytes(VoxelType::Float32), 4u);
  EXPECT_FALSE(vs::parseVoxelType("int8"));
  EXPECT_FALSE(vs::parseVoxelType(""));
}

TEST(VolumeDims, AcceptsLimitsRejectsZeroAndAbsurd) {
  EXPECT_NO_THROW(vs::checkDims({1, 1, 1}, "f.raw", "volume.dims"));
  EXPECT_NO_THROW(vs::checkDims({vs::kMaxVolumeAxis, 1, 1}, "f.raw", "volume.dims"));
  EXPECT_NO_THROW(vs::checkDims({2048, 1024, 1024}, "f.raw", "volume.dims"));  // exactly 2^31
  EXPECT_INPUT_ERROR(vs::checkDims({0, 5, 3}, "f.raw", "volume.dims"), "f.raw", "volume.dims",
                     "0x5x3");
  EXPECT_INPUT_ERROR(vs::checkDims({7, -1, 3}, "f.raw", "volume.dims"), "f.raw", "volume.dims",
                     "7x-1x3");
  EXPECT_INPUT_ERROR(vs::checkDims({100000, 1, 1}, "f.raw", "volume.dims"), "f.raw", "volume.dims",
                     "100000x1x1");
  EXPECT_INPUT_ERROR(vs::checkDims({4096, 4096, 4096}, "f.nrrd", "sizes"), "f.nrrd", "sizes",
                     "4096x4096x4096");
}

TEST(VolumeWindow, ApplyWindowClampsAndKeepsGeometry) {
  RawGrid g;
  g.dims = {5, 1, 1};
  g.spacing = {0.5, 2.0, 3.0};
  g.values = {-10.0f, 0.0f, 50.0f, 100.0f, 200.0f};
  const vs::Volume v = vs::applyWindow(g, {0.0, 100.0});
  EXPECT_EQ(v.dims, g.dims);
  EXPECT_EQ(v.spacing, g.spacing);
  EXPECT_EQ(v.intensity, (std::vector<float>{0.0f, 0.0f, 0.5f, 1.0f, 1.0f}));
  const vs::Volume shifted = vs::applyWindow(g, {50.0, 150.0});
  EXPECT_EQ(shifted.intensity, (std::vector<float>{0.0f, 0.0f, 0.0f, 0.5f, 1.0f}));
}

TEST(VolumeWindow, DefaultWindowRules) {
  RawGrid g;
  g.dims = {3, 1, 1};
  g.values = {3.0f, 7.0f, 5.0f};
  g.type = VoxelType::UInt8;
  EXPECT_EQ(vs::defaultWindow(g), glm::dvec2(0.0, 255.0));
  g.type = VoxelType::UInt16;
  EXPECT_EQ(vs::defaultWindow(g), glm::dvec2(0.0, 65535.0));
  g.type = VoxelType::Float32;
  g.values = {-2.5f, 7.0f, 5.0f};
  EXPECT_EQ(vs::defaultWindow(g), glm::dvec2(-2.5, 7.0));
  g.values = {4.0f, 4.0f, 4.0f};
  EXPECT_EQ(vs::defaultWindow(g), glm::dvec2(4.0, 5.0));
}

// ---- round trips --------------------------------------------------------------------------

TEST(VolumeRoundTrip, Vdb) {
  const fs::path dir = testDir("vdb");
  const RawGrid g = makeGrid(VoxelType::Float32);
  const std::string path = (dir / "grad.vdb").string();
  vs::writeVdb(path, g, "density");
  expectSameGrid(g, vs::readVdb(path, "density"));
  expectSameGrid(g, vs::readVdb(path, ""));  // first float grid
  expectSameGrid(g, vs::loadRawGrid(sourceFor(path)));

  // Uniform spacing takes the other transform path.
  const RawGrid uniform = makeGrid(VoxelType::Float32, {4, 6, 2}, glm::dvec3(0.75));
  const std::string upath = (dir / "uniform.vdb").string();
  vs::writeVdb(upath, uniform, "");
  expectSameGrid(uniform, vs::readVdb(upath, ""));
}

TEST(VolumeRoundTrip, RawAllTypesBothEndians) {
  const fs::path dir = testDir("raw");
  for (VoxelType t : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Float32}) {
    for (bool big : {false, true}) {
      SCOPED_TRACE(std::string(vs::voxelTypeName(t)) + (big ? " big" : " little"));
      const RawGrid g = makeGrid(t);
      const std::string path =
          (dir / (std::string("v_") + vs::voxelTypeName(t) + (big ? "_be" : "_le") + ".raw"))
              .string();
      vs::writeRaw(path, g, big);
      EXPECT_EQ(fs::file_size(path), g.values.size() * vs::voxelTypeBytes(t));
      RawGrid back = vs::readRaw(path, g.dims, t, big);
      expectSameGrid(g, back, false);
      EXPECT_FALSE(back.spacingFromFile);
      EXPECT_EQ(back.spacing, glm::dvec3(1.0));
      if (t != VoxelType::UInt8) {
        // The wrong byte order must give different data, or the swap was not exercised.
        EXPECT_NE(vs::readRaw(path, g.dims, t, !big).values, g.values);
      }
    }
  }
}

TEST(VolumeRoundTrip, RawNamePatternAndOverrides) {
  const fs::path dir = testDir("raw_name");
  const RawGrid g = makeGrid(VoxelType::UInt16);
  const fs::path named = dir / "ct_head_7x5x3_uint16.raw";
  vs::writeRaw(named.string(), g);
  expectSameGrid(g, vs::readRawAuto(sourceFor(named)), false);
  expectSameGrid(g, vs::loadRawGrid(sourceFor(named)), false);

  // Explicit dims and type win over the name.
  const fs::path misnamed = dir / "wrong_2x2x2_uint8.raw";
  fs::copy_file(named, misnamed);
  vs::VolumeSource src = sourceFor(misnamed);
  src.dims = g.dims;
  src.type = "uint16";
  expectSameGrid(g, vs::readRawAuto(src), false);

  // Big endian through the scene's endian field.
  const fs::path big = dir / "big_7x5x3_float32.raw";
  const RawGrid f = makeGrid(VoxelType::Float32);
  vs::writeRaw(big.string(), f, true);
  vs::VolumeSource bigSrc = sourceFor(big);
  bigSrc.endian = "big";
  expectSameGrid(f, vs::loadRawGrid(bigSrc), false);

  // No dims anywhere.
  const fs::path plain = dir / "plain.raw";
  fs::copy_file(named, plain);
  EXPECT_INPUT_ERROR(vs::readRawAuto(sourceFor(plain)), "plain.raw", "volume.dims",
                     "name_WxHxD_type.raw");
  vs::VolumeSource typeOnly = sourceFor(plain);
  typeOnly.type = "uint16";
  EXPECT_INPUT_ERROR(vs::loadRawGrid(typeOnly), "plain.raw", "volume.dims", "");
}

TEST(VolumeRoundTrip, VoreenDat) {
  const fs::path dir = testDir("dat");
  for (VoxelType t : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Float32}) {
    SCOPED_TRACE(vs::voxelTypeName(t));
    const RawGrid g = makeGrid(t);
    const fs::path dat = dir / (std::string("vol_") + vs::voxelTypeName(t) + ".dat");
    vs::writeDat(dat.string(), g);
    EXPECT_TRUE(fs::exists(dir / (dat.stem().string() + ".raw")));
    expectSameGrid(g, vs::readDat(dat.string()));
    expectSameGrid(g, vs::loadRawGrid(sourceFor(dat)));
  }
}

TEST(VolumeRoundTrip, VoreenDatHandWritten) {
  const fs::path dir = testDir("dat_hand");
  const RawGrid g = makeGrid(VoxelType::UInt8, {7, 5, 3}, {1.0, 1.0, 1.0});
  fs::create_directories(dir / "data");
  vs::writeRaw((dir / "data" / "head.raw").string(), g);
  // Mixed-case keys, CRLF, extra spaces, unknown keys, no SliceThickness.
  writeText(dir / "head.dat",
            "objectfilename:   data/head.raw\r\nTaggedFileName: ---\r\nRESOLUTION: 7 5 3\r\n"
            "Format: UCHAR\r\nModality: CT\r\n\r\n");
  const RawGrid back = vs::readDat((dir / "head.dat").string());
  expectSameGrid(g, back, false);
  EXPECT_FALSE(back.spacingFromFile);
  EXPECT_EQ(back.spacing, glm::dvec3(1.0));
}

TEST(VolumeRoundTrip, NrrdAttachedAndDetachedRawAndGzip) {
  const fs::path dir = testDir("nrrd");
  for (VoxelType t : {VoxelType::UInt8, VoxelType::UInt16, VoxelType::Float32}) {
    for (const char* ext : {".nrrd", ".nhdr"}) {
      for (bool gzip : {false, true}) {
        const std::string name =
            std::string("vol_") + vs::voxelTypeName(t) + (gzip ? "_gz" : "_raw") + ext;
        SCOPED_TRACE(name);
        const RawGrid g = makeGrid(t);
        const fs::path path = dir / name;
        vs::writeNrrd(path.string(), g, gzip);
        if (std::string(ext) == ".nhdr") {
          EXPECT_TRUE(fs::exists(dir / (path.stem().string() + (gzip ? ".raw.gz" : ".raw"))));
        }
        expectSameGrid(g, vs::readNrrd(path.string()));
        expectSameGrid(g, vs::loadRawGrid(sourceFor(path)));
      }
    }
  }
}

TEST(VolumeRoundTrip, NrrdHandWrittenBigEndianSpaceDirections) {
  const fs::path dir = testDir("nrrd_hand");
  const RawGrid g = makeGrid(VoxelType::UInt16);
  vs::writeRaw((dir / "be.raw").string(), g, true);
  writeText(dir / "be.nhdr",
            "NRRD0005\n# a comment\ntype: unsigned short\ndimension: 3\nsizes: 7 5 3\n"
            "space: right-anterior-superior\n"
            "space directions: (0.5,0,0) (0, 0, -1.25) (0,2,0)\nkinds: domain domain domain\n"
            "endian: big\nencoding: raw\nmodality:=CT\ndatafile: be.raw\n");
  const RawGrid back = vs::readNrrd((dir / "be.nhdr").string());
  expectSameGrid(g, back);
}

// ---- bad input ----------------------------------------------------------------------------

TEST(VolumeErrors, MissingFile) {
  const fs::path dir = testDir("missing");
  for (const char* name :
       {"none.raw", "none_7x5x3_uint8.raw", "none.dat", "none.nrrd", "none.nhdr", "none.vdb"}) {
    const std::string path = (dir / name).string();
    EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(path)), path, "volume.file", "file not found");
  }
  const std::string raw = (dir / "none.raw").string();
  EXPECT_INPUT_ERROR(vs::readRaw(raw, {7, 5, 3}, VoxelType::UInt8, false), raw, "volume.file",
                     "file not found");
  const std::string nrrd = (dir / "none.nrrd").string();
  EXPECT_INPUT_ERROR(vs::readNrrd(nrrd), nrrd, "volume.file", "file not found");
  const std::string dat = (dir / "none.dat").string();
  EXPECT_INPUT_ERROR(vs::readDat(dat), dat, "volume.file", "file not found");
  const std::string vdb = (dir / "none.vdb").string();
  EXPECT_INPUT_ERROR(vs::readVdb(vdb, ""), vdb, "volume.file", "file not found");

  // A header whose data file is missing names the header's field.
  writeText(dir / "lost.nhdr",
            "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
            "data file: lost.raw\n");
  EXPECT_INPUT_ERROR(vs::readNrrd((dir / "lost.nhdr").string()), "lost.nhdr", "data file",
                     "lost.raw");
  writeText(dir / "lost.dat", "ObjectFileName: lost.raw\nResolution: 2 2 2\nFormat: UCHAR\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "lost.dat").string()), "lost.dat", "ObjectFileName",
                     "lost.raw");

  vs::VolumeSource builtin;
  builtin.builtin = "sphere";
  builtin.sceneFile = "scene.json";
  EXPECT_INPUT_ERROR(vs::loadRawGrid(builtin), "scene.json", "volume.file", "sphere");
}

TEST(VolumeErrors, WrongRawSize) {
  const fs::path dir = testDir("raw_size");
  const std::string path = (dir / "ct.raw").string();
  writeText(path, std::string(1000, '\x01'));
  EXPECT_INPUT_ERROR(vs::readRaw(path, {10, 10, 11}, VoxelType::UInt8, false), path, "volume.dims",
                     "size 1000 bytes does not match dims 10x10x11 uint8 (1100 bytes)");
  EXPECT_INPUT_ERROR(vs::readRaw(path, {10, 10, 9}, VoxelType::UInt8, false), path, "volume.dims",
                     "size 1000 bytes does not match dims 10x10x9 uint8 (900 bytes)");
  EXPECT_INPUT_ERROR(vs::readRaw(path, {10, 10, 3}, VoxelType::Float32, false), path, "volume.dims",
                     "(1200 bytes)");
}

TEST(VolumeErrors, WrongRawSizeAcceptsExact) {
  const fs::path dir = testDir("raw_exact");
  const std::string path = (dir / "ct.raw").string();
  writeText(path, std::string(1000, '\x01'));
  EXPECT_EQ(vs::readRaw(path, {10, 10, 5}, VoxelType::UInt16, false).values.size(), 500u);
  const std::string named = (dir / "ct_10x10x11_uint8.raw").string();
  writeText(named, std::string(1000, '\x01'));
  EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(named)), named, "volume.dims", "1100 bytes");
}

TEST(VolumeErrors, DatWrongSizeAndMissingKeys) {
  const fs::path dir = testDir("dat_bad");
  writeText(dir / "short.raw", std::string(1000, '\0'));
  writeText(dir / "short.dat", "ObjectFileName: short.raw\nResolution: 10 10 11\nFormat: UCHAR\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "short.dat").string()), "short.dat", "Resolution",
                     "size 1000 bytes does not match dims 10x10x11 uint8 (1100 bytes)");

  writeText(dir / "nores.dat", "ObjectFileName: short.raw\nFormat: UCHAR\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "nores.dat").string()), "nores.dat", "Resolution",
                     "missing");
  writeText(dir / "noformat.dat", "ObjectFileName: short.raw\nResolution: 10 10 10\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "noformat.dat").string()), "noformat.dat", "Format",
                     "missing");
  writeText(dir / "badres.dat",
            "ObjectFileName: short.raw\nResolution: 10 ten 10\nFormat: UCHAR\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "badres.dat").string()), "badres.dat", "Resolution",
                     "3 integers");
  writeText(dir / "model.dat",
            "ObjectFileName: short.raw\nResolution: 10 10 10\nFormat: UCHAR\nObjectModel: RGBA\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "model.dat").string()), "model.dat", "ObjectModel", "RGBA");
  writeText(dir / "fmt.dat", "ObjectFileName: short.raw\nResolution: 10 10 10\nFormat: DOUBLE\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "fmt.dat").string()), "fmt.dat", "Format", "DOUBLE");
  // Binary garbage fed to the .dat reader.
  writeText(dir / "garbage.dat", std::string("\x89PNG\x00\x01\x02\xff\xfe", 9));
  EXPECT_INPUT_ERROR(vs::readDat((dir / "garbage.dat").string()), "garbage.dat", "line 1",
                     "Key: value");
}

TEST(VolumeErrors, NrrdTruncatedAndWrongSizes) {
  const fs::path dir = testDir("nrrd_trunc");
  const RawGrid g = makeGrid(VoxelType::Float32);
  const std::string path = (dir / "t.nrrd").string();
  vs::writeNrrd(path, g, false);
  fs::resize_file(path, fs::file_size(path) - 10);
  EXPECT_INPUT_ERROR(vs::readNrrd(path), path, "sizes",
                     "size 410 bytes does not match sizes 7x5x3 float32 (420 bytes)");

  // Too much attached data.
  const std::string longer = (dir / "long.nrrd").string();
  vs::writeNrrd(longer, g, false);
  { std::ofstream(longer, std::ios::binary | std::ios::app) << "extra"; }
  EXPECT_INPUT_ERROR(vs::readNrrd(longer), longer, "sizes", "425 bytes");

  // A cut gzip stream.
  const std::string gz = (dir / "t_gz.nrrd").string();
  vs::writeNrrd(gz, g, true);
  fs::resize_file(gz, fs::file_size(gz) - 12);
  EXPECT_INPUT_ERROR(vs::readNrrd(gz), gz, "encoding", "");

  // A valid gzip stream that holds fewer, or more, bytes than sizes says.
  struct Case {
    const char* file;
    const char* sizes;
    const char* detail;
  };
  for (const Case& c : {Case{"more.nrrd", "sizes: 7 5 4", "(560 bytes)"},
                        Case{"less.nrrd", "sizes: 7 5 2", "(280 bytes)"}}) {
    const std::string p = (dir / c.file).string();
    vs::writeNrrd(p, g, true);
    std::string text = readText(p);
    text.replace(text.find("sizes: 7 5 3"), 12, c.sizes);
    writeText(p, text);
    EXPECT_INPUT_ERROR(vs::readNrrd(p), p, "sizes", c.detail);
    EXPECT_INPUT_ERROR(vs::readNrrd(p), p, "sizes", "420 bytes");
  }
}

TEST(VolumeErrors, NrrdGzipGarbage) {
  const fs::path dir = testDir("nrrd_garbage");
  std::string text = "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4 4 4\nencoding: gzip\n\n";
  for (int i = 0; i < 200; ++i) text += char((i * 37 + 11) & 0xff);
  writeText(dir / "g.nrrd", text);
  EXPECT_INPUT_ERROR(vs::readNrrd((dir / "g.nrrd").string()), "g.nrrd", "encoding", "gzip");
}

TEST(VolumeErrors, NrrdHeaderFields) {
  const fs::path dir = testDir("nrrd_fields");
  const std::string ok = "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  const auto check = [&](const std::string& name, const std::string& header,
                         const std::string& field, const std::string& detail) {
    writeText(dir / name, header + "\n" + std::string(8, '\0'));
    EXPECT_INPUT_ERROR(vs::readNrrd((dir / name).string()), name, field, detail);
  };
  check("double.nrrd", "NRRD0004\ntype: double\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n",
        "type", "double");
  check("dim2.nrrd", "NRRD0004\ntype: uchar\ndimension: 2\nsizes: 2 4\nencoding: raw\n",
        "dimension", "dimension 2");
  check("magic.nrrd", "NRRD0009\n" + ok, "magic", "NRRD0009");
  check("ascii.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n",
        "encoding", "ascii");
  check("skip.nrrd", "NRRD0004\n" + ok + "byte skip: 4\n", "byte skip", "only 0");
  check("endian.nrrd", "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 2 2 1\nencoding: raw\n",
        "endian", "missing");
  check("nosizes.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nencoding: raw\n", "sizes", "missing");
  check("badsizes.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 x 2\nencoding: raw\n",
        "sizes", "3 integers");
  check("huge.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 4096 4096 4096\nencoding: raw\n",
        "sizes", "4096x4096x4096");
  check("zero.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 0 2\nencoding: raw\n", "sizes",
        "2x0x2");
  check("spacing.nrrd", "NRRD0004\n" + ok + "spacings: 1 -2 1\n", "spacings", "-2");
  check("dirs.nrrd", "NRRD0004\n" + ok + "space directions: (1,0,0) (0,1,0)\n", "space directions",
        "(0,1,0)");
  check("nofield.nrrd", "NRRD0004\n" + ok + "this line has no separator\n", "line 6",
        "field: value");
  // Random binary bytes are not a NRRD.
  writeText(dir / "bin.nrrd", std::string("\x00\xff\x13\x37\n\n\x01\x02", 8));
  EXPECT_INPUT_ERROR(vs::readNrrd((dir / "bin.nrrd").string()), "bin.nrrd", "magic", "NRRD0001");
}

TEST(VolumeErrors, NonFiniteVoxels) {
  const fs::path dir = testDir("nonfinite");
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    RawGrid g = makeGrid(VoxelType::Float32);
    g.values[3 + 7 * (2 + 5 * 1)] = bad;  // voxel (3,2,1)
    const std::string path = (dir / "bad_7x5x3_float32.raw").string();
    vs::writeRaw(path, g);
    const std::string shown = std::isnan(bad) ? "nan" : (bad > 0 ? "inf" : "-inf");
    EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(path)), path, "data", "(3,2,1) is " + shown);
    EXPECT_INPUT_ERROR(vs::checkFinite(g, "direct.raw"), "direct.raw", "data", "(3,2,1)");
  }
}

TEST(VolumeErrors, ZeroAndAbsurdDims) {
  const fs::path dir = testDir("dims");
  const std::string path = (dir / "any.raw").string();
  writeText(path, std::string(105, '\0'));
  EXPECT_INPUT_ERROR(vs::readRaw(path, {0, 5, 3}, VoxelType::UInt8, false), path, "volume.dims",
                     "0x5x3");
  EXPECT_INPUT_ERROR(vs::readRaw(path, {100000, 1, 1}, VoxelType::UInt8, false), path,
                     "volume.dims", "100000x1x1");
  EXPECT_INPUT_ERROR(vs::readRaw(path, {4096, 4096, 4096}, VoxelType::Float32, false), path,
                     "volume.dims", "4096x4096x4096");
  // Absurd dims in a file name are rejected before any allocation.
  const std::string named = (dir / "x_99999999999x1x1_uint8.raw").string();
  writeText(named, "x");
  EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(named)), named, "volume.dims",
                     "above the limit of 16384 per axis");
  const std::string big = (dir / "x_99999x1x1_uint8.raw").string();
  writeText(big, "x");
  EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(big)), big, "volume.dims", "above the limit");
  writeText(dir / "huge.dat", "ObjectFileName: any.raw\nResolution: 100000 1 1\nFormat: UCHAR\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "huge.dat").string()), "huge.dat", "Resolution",
                     "100000x1x1");
}

TEST(VolumeErrors, VdbUnknownGridAndGarbage) {
  const fs::path dir = testDir("vdb_bad");
  const std::string path = (dir / "g.vdb").string();
  vs::writeVdb(path, makeGrid(VoxelType::Float32), "density");
  EXPECT_INPUT_ERROR(vs::readVdb(path, "temperature"), path, "volume.grid", "'density'");
  vs::VolumeSource src = sourceFor(path);
  src.grid = "temperature";
  EXPECT_INPUT_ERROR(vs::loadRawGrid(src), path, "volume.grid", "temperature");

  const std::string garbage = (dir / "garbage.vdb").string();
  writeText(garbage, "this is not an OpenVDB file at all");
  EXPECT_INPUT_ERROR(vs::readVdb(garbage, ""), garbage, "volume.file", "OpenVDB");

  RawGrid empty = makeGrid(VoxelType::Float32);
  std::fill(empty.values.begin(), empty.values.end(), 0.0f);
  const std::string zeros = (dir / "zeros.vdb").string();
  vs::writeVdb(zeros, empty, "density");  // all zero: the stored box still gives the dims
  expectSameGrid(empty, vs::readVdb(zeros, ""));
}

TEST(VolumeErrors, DatDuplicateKeyIsRejected) {
  const fs::path dir = testDir("dat_duplicate");
  writeText(dir / "v.raw", std::string(8, '\x01'));
  const std::string ok = "ObjectFileName: v.raw\nResolution: 2 2 2\nFormat: UCHAR\n";
  writeText(dir / "ok.dat", ok);
  EXPECT_NO_THROW(vs::readDat((dir / "ok.dat").string()));
  // Keys are case-insensitive, so "resolution" repeats "Resolution".
  writeText(dir / "dup.dat", ok + "resolution: 1 1 8\n");
  EXPECT_INPUT_ERROR(vs::readDat((dir / "dup.dat").string()), "dup.dat", "resolution",
                     "duplicate key (line 4)");
}

TEST(VolumeErrors, NrrdDuplicateFieldIsRejected) {
  const fs::path dir = testDir("nrrd_duplicate");
  writeText(dir / "v.raw", std::string(8, '\x01'));
  const std::string head = "NRRD0005\ntype: uchar\ndimension: 3\nsizes: 2 2 2\n";
  const std::string tail = "encoding: raw\ndata file: v.raw\n";
  writeText(dir / "ok.nhdr", head + tail);
  EXPECT_NO_THROW(vs::readNrrd((dir / "ok.nhdr").string()));
  writeText(dir / "dup.nhdr", head + "sizes: 1 1 8\n" + tail);
  EXPECT_INPUT_ERROR(vs::readNrrd((dir / "dup.nhdr").string()), "dup.nhdr", "sizes",
                     "duplicate field (line 5)");
  writeText(dir / "syn.nhdr", head + "datafile: v.raw\n" + tail);
  EXPECT_INPUT_ERROR(vs::readNrrd((dir / "syn.nhdr").string()), "syn.nhdr", "data file",
                     "duplicate field");
  // Key-value pairs (":=") are free-form and may repeat.
  writeText(dir / "kv.nhdr", head + "note:=a\nnote:=b\n" + tail);
  EXPECT_NO_THROW(vs::readNrrd((dir / "kv.nhdr").string()));
}

TEST(VolumeErrors, UnknownExtensionNeedsFormat) {
  const fs::path dir = testDir("ext");
  const std::string path = (dir / "v.bin").string();
  writeText(path, std::string(8, '\0'));
  EXPECT_INPUT_ERROR(vs::loadRawGrid(sourceFor(path)), "scene.json", "volume.format", "v.bin");
  vs::VolumeSource src = sourceFor(path);
  src.format = "raw";
  src.dims = {2, 2, 2};
  src.type = "uint8";
  EXPECT_EQ(vs::loadRawGrid(src).values.size(), 8u);
}

TEST(VolumeWrite, FailedWriteLeavesNothingAndThrows) {
  const fs::path dir = testDir("write_fail");
  const fs::path missing = dir / "no_such_dir";
  const RawGrid g = makeGrid(VoxelType::UInt8);
  const std::vector<std::pair<std::string, std::function<void(const std::string&)>>> writers = {
      {"v.raw", [&](const std::string& p) { vs::writeRaw(p, g); }},
      {"v.dat", [&](const std::string& p) { vs::writeDat(p, g); }},
      {"v.nrrd", [&](const std::string& p) { vs::writeNrrd(p, g, true); }},
      {"v.nhdr", [&](const std::string& p) { vs::writeNrrd(p, g, false); }},
      {"v.vdb", [&](const std::string& p) { vs::writeVdb(p, g, "density"); }},
  };
  for (const auto& [name, write] : writers) {
    const std::string target = (missing / name).string();
    EXPECT_INPUT_ERROR(write(target), target, "output", "does not exist");
    EXPECT_FALSE(fs::exists(missing));
  }
  // A target that is a directory fails too, and leaves no temporary file beside it.
  fs::create_directories(dir / "taken.raw");
  EXPECT_INPUT_ERROR(vs::writeRaw((dir / "taken.raw").string(), g), "taken.raw", "output",
                     "directory");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  EXPECT_TRUE(fs::is_empty(dir / "taken.raw"));
}

}  // namespace
