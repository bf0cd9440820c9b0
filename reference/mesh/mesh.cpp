#include "mesh/mesh.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <sstream>

#include "base/error.h"

namespace vs {
namespace {

constexpr double kPi = 3.14159265358979323846;

void addQuad(TriangleMesh& m, uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
  m.triangles.emplace_back(a, b, c);
  m.triangles.emplace_back(a, c, d);
}

// Assimp's PLY reader can hang on a malformed header and abort on a truncated body, so every
// PLY is first walked here: the header's grammar, then each element row against it (tokens or
// bytes, list lengths, face indices below the vertex count). Only a file that passes reaches
// assimp.
[[noreturn]] void failPly(const std::string& file, const std::string& field,
                          const std::string& msg) {
  throw InputError(file, field, "malformed PLY: " + msg);
}

// Rows one element may declare, and the digits of that count.
constexpr uint64_t kMaxPlyRows = 100000000;
constexpr size_t kMaxPlyCountDigits = 9;
// Bytes of header read before a file without end_header is refused.
constexpr size_t kMaxPlyHeaderBytes = 65536;
// Entries one list property may hold in a row.
constexpr double kMaxPlyListLength = 1024;
// Bytes of the widest property type (double).
constexpr int kMaxPlyTypeBytes = 8;

bool isAsciiDigit(char c) { return c >= '0' && c <= '9'; }

// An element or property name: a word that does not start with a digit.
bool isPlyName(const std::string& name) { return !name.empty() && !isAsciiDigit(name[0]); }

// A byte no PLY header line holds: a control character other than the tab.
bool isHeaderControl(char c) {
  const auto u = static_cast<unsigned char>(c);
  return (u < 0x20 && c != '\t') || u == 0x7f;
}

// The PLY file being checked, and where its messages point.
struct PlyFile {
  std::ifstream in;
  const std::string& file;
  const std::string& field;
  [[noreturn]] void fail(const std::string& msg) const { failPly(file, field, msg); }
};

struct PlyProperty {
  int size = 0, countSize = 0;  // bytes; countSize > 0: a list with counts of that size
  bool isFloat = false;
  std::string name;
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> props;
};

struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
};

// ---- The header -------------------------------------------------------------------------------

int plyTypeBytes(const PlyFile& ply, const std::string& type) {
  static const std::pair<const char*, int> sizes[] = {
      {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
      {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
      {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
  for (const auto& [name, bytes] : sizes)
    if (type == name) return bytes;
  ply.fail("unknown property type '" + type + "'");
}

// The next header line (line number n, from 0) without its '\r', refused if the header runs
// past its bound or holds a control character.
std::string readPlyHeaderLine(PlyFile& ply, int n, size_t& headerBytes) {
  std::string line;
  if (!std::getline(ply.in, line) || headerBytes > kMaxPlyHeaderBytes)
    ply.fail("no end_header in the first 64 KB");
  headerBytes += line.size() + 1;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  // Header lines are text: the stream below splits words at '\v' and '\f' as well, assimp
  // does not, and it hunts past an "end_header\v" line for ever.
  if (std::any_of(line.begin(), line.end(), isHeaderControl))
    ply.fail("a control character in header line " + std::to_string(n + 1));
  return line;
}

// The rest of a "format" line, into header.format.
void parsePlyFormat(const PlyFile& ply, std::istringstream& words, PlyHeader& header) {
  // Assimp reads the data by another format line than the last and leaks the mesh.
  if (!header.format.empty()) ply.fail("a second format line");
  words >> header.format;
  const std::string& f = header.format;
  if (f != "ascii" && f != "binary_little_endian" && f != "binary_big_endian")
    ply.fail("unknown format '" + f + "'");
}

// The rest of an "element" line.
PlyElement parsePlyElement(const PlyFile& ply, std::istringstream& words, const std::string& line) {
  // "element <name> <count>" and nothing else, the count in plain digits: assimp reads a
  // digit-led name as the count (1.4e9 rows from "element 555...5vertex 3" made it allocate
  // 92 GB) and stops a count at any non-digit ("1e3" is 1 row there).
  PlyElement e;
  std::string countText, extra;
  words >> e.name >> countText;
  const bool digits = !countText.empty() && countText.size() <= kMaxPlyCountDigits &&
                      std::all_of(countText.begin(), countText.end(), isAsciiDigit);
  if (!isPlyName(e.name) || !digits || (words >> extra) || std::stoull(countText) > kMaxPlyRows)
    ply.fail("bad element line '" + line + "'");
  e.count = std::stoull(countText);
  return e;
}

// The rest of a "property" line: "<type> <name>" or "list <count type> <type> <name>".
PlyProperty parsePlyProperty(const PlyFile& ply, std::istringstream& words,
                             const std::string& line) {
  PlyProperty p;
  std::string type;
  words >> type;
  if (type == "list") {
    std::string countType, itemType;
    words >> countType >> itemType;
    p.countSize = plyTypeBytes(ply, countType);
    type = itemType;
  }
  p.size = plyTypeBytes(ply, type);
  p.isFloat = type.find("float") == 0 || type == "double";
  std::string extra;
  words >> p.name;
  if (!words || !isPlyName(p.name) || (words >> extra))
    ply.fail("bad property line '" + line + "'");
  return p;
}

// One header line after the first; false at end_header.
bool parsePlyHeaderLine(const PlyFile& ply, const std::string& line, PlyHeader& header) {
  std::istringstream words(line);
  std::string key;
  words >> key;
  if (key == "end_header") return false;
  if (key == "comment" || key == "obj_info" || key.empty()) return true;
  if (key == "format") {
    parsePlyFormat(ply, words, header);
  } else if (key == "element") {
    header.elements.push_back(parsePlyElement(ply, words, line));
  } else if (key == "property") {
    if (header.elements.empty()) ply.fail("a property before any element");
    header.elements.back().props.push_back(parsePlyProperty(ply, words, line));
  } else {
    ply.fail("unknown header line '" + line + "'");
  }
  return true;
}

// The first line, whose first word must be "ply".
void checkPlyMagic(const PlyFile& ply, const std::string& line) {
  std::istringstream words(line);
  std::string key;
  words >> key;
  if (key != "ply") ply.fail("the first line is not 'ply'");
}

// Every line from "ply" to end_header.
PlyHeader readPlyHeader(PlyFile& ply) {
  PlyHeader header;
  size_t headerBytes = 0;
  checkPlyMagic(ply, readPlyHeaderLine(ply, 0, headerBytes));
  for (int n = 1;; ++n)
    if (!parsePlyHeaderLine(ply, readPlyHeaderLine(ply, n, headerBytes), header)) break;
  if (header.format.empty()) ply.fail("no format line");
  return header;
}

// ---- The rows ---------------------------------------------------------------------------------

// Reads property values from the body, in the header's format.
class PlyRowReader {
 public:
  PlyRowReader(PlyFile& ply, const std::string& format)
      : ply_(ply), ascii_(format == "ascii"), swap_(format == "binary_big_endian") {}

  bool ascii() const { return ascii_; }

  // One value of `size` bytes (binary) or the row's next word (ASCII).
  double value(int size, bool isFloat) {
    return ascii_ ? asciiValue() : binaryValue(size, isFloat);
  }

  // ASCII rows as assimp reads them: one row a line (blank lines between rows skipped), words
  // split at spaces and tabs. Assimp aborts on a row spread over lines or split at another
  // control character, so each row must be one line holding exactly its properties' values.
  void nextAsciiRow() {
    words_.clear();
    wordsUsed_ = 0;
    std::string text;
    while (words_.empty()) {
      if (!std::getline(ply_.in, text)) ply_.fail("the file ends inside its data");
      if (!text.empty() && text.back() == '\r') text.pop_back();
      if (std::any_of(text.begin(), text.end(), isHeaderControl))
        ply_.fail("a control character in the data");
      std::istringstream ws(text);  // the line has no '\v' or '\f' left to split at
      for (std::string w; ws >> w;) words_.push_back(w);
    }
  }

  size_t rowWords() const { return words_.size(); }
  size_t rowWordsUsed() const { return wordsUsed_; }

  [[noreturn]] void fail(const std::string& msg) const { ply_.fail(msg); }

 private:
  double binaryValue(int size, bool isFloat) {
    unsigned char b[kMaxPlyTypeBytes] = {};
    if (!ply_.in.read(reinterpret_cast<char*>(b), size)) ply_.fail("the file ends inside its data");
    if (swap_)
      for (int k = 0; k < size / 2; ++k) std::swap(b[k], b[size - 1 - k]);
    if (isFloat) {
      if (size == 4) {
        float f;
        std::memcpy(&f, b, 4);
        return f;
      }
      double d;
      std::memcpy(&d, b, 8);
      return d;
    }
    uint64_t u = 0;
    std::memcpy(&u, b, size_t(size));  // little-endian host
    return double(u);
  }

  double asciiValue() {
    if (wordsUsed_ == words_.size()) ply_.fail("a row ends before its last property");
    const std::string& tok = words_[wordsUsed_++];
    double v;
    auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || ptr != tok.data() + tok.size())
      ply_.fail("'" + tok + "' is not a number");
    return v;
  }

  PlyFile& ply_;
  const bool ascii_, swap_;
  std::vector<std::string> words_;  // the current ASCII row
  size_t wordsUsed_ = 0;
};

// One list property of row `row` of element `e`: its length, then its entries.
void checkPlyList(PlyRowReader& rows, const PlyElement& e, const PlyProperty& p, uint64_t row,
                  uint64_t vertices) {
  const double count = rows.value(p.countSize, false);
  if (count < 0 || count > kMaxPlyListLength || count != std::floor(count))
    rows.fail("list length " + std::to_string(count) + " in element '" + e.name + "'");
  // Assimp's triangulation asserts (and aborts) on a face whose index list is empty.
  const bool indices = e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
  if (indices && count == 0) rows.fail("face " + std::to_string(row) + " has no vertex indices");
  for (int k = 0; k < int(count); ++k) {
    const double v = rows.value(p.size, p.isFloat);
    // Written so that a NaN index (a float list, or "nan" in ASCII) fails too.
    if (e.name == "face" && !(v >= 0 && v < double(vertices)))
      rows.fail("face " + std::to_string(row) + " indexes past the " + std::to_string(vertices) +
                " vertices");
  }
}

// Row `row` of element `e`: every property, and in ASCII no word left over.
void checkPlyRow(PlyRowReader& rows, const PlyElement& e, uint64_t row, uint64_t vertices) {
  if (rows.ascii() && !e.props.empty()) rows.nextAsciiRow();
  for (const auto& p : e.props) {
    if (p.countSize == 0)
      rows.value(p.size, p.isFloat);
    else
      checkPlyList(rows, e, p, row, vertices);
  }
  if (rows.ascii() && rows.rowWordsUsed() != rows.rowWords())
    rows.fail("row " + std::to_string(row) + " of element '" + e.name + "' has " +
              std::to_string(rows.rowWords()) + " values, its properties take " +
              std::to_string(rows.rowWordsUsed()));
}

// Every row of every element, in the order the header declares them.
void checkPlyRows(PlyFile& ply, const PlyHeader& header) {
  uint64_t vertices = 0;
  for (const auto& e : header.elements)
    if (e.name == "vertex") vertices = e.count;
  PlyRowReader rows(ply, header.format);
  for (const auto& e : header.elements)
    for (uint64_t r = 0; r < e.count; ++r) checkPlyRow(rows, e, r, vertices);
}

void checkPlyStructure(const std::string& file, const std::string& field) {
  PlyFile ply{std::ifstream(file, std::ios::binary), file, field};
  if (!ply.in) throw InputError(file, field, "cannot open the file");
  const PlyHeader header = readPlyHeader(ply);
  checkPlyRows(ply, header);
}

TriangleMesh readMeshFile(const std::string& file, const std::string& field) {
  std::string ext = std::filesystem::path(file).extension().string();
  for (auto& ch : ext) ch = char(std::tolower(ch));
  if (ext == ".ply") checkPlyStructure(file, field);
  Assimp::Importer importer;
  // Faces become triangles; point and line primitives are dropped (they cannot occlude).
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* sc = importer.ReadFile(
      file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (!sc || (sc->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !sc->mRootNode)
    throw InputError(file, field, std::string("cannot read mesh: ") + importer.GetErrorString());
  TriangleMesh m;
  m.name = file;
  // Every mesh of the file, with the node transforms applied (an OBJ has identity nodes).
  std::vector<std::pair<const aiNode*, aiMatrix4x4>> stack{{sc->mRootNode, aiMatrix4x4()}};
  while (!stack.empty()) {
    auto [node, parent] = stack.back();
    stack.pop_back();
    aiMatrix4x4 xf = parent * node->mTransformation;
    for (unsigned k = 0; k < node->mNumMeshes; ++k) {
      const aiMesh* am = sc->mMeshes[node->mMeshes[k]];
      const uint32_t base = uint32_t(m.positionsWorld.size());
      for (unsigned v = 0; v < am->mNumVertices; ++v) {
        aiVector3D p = xf * am->mVertices[v];
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
          throw InputError(file, field, "vertex " + std::to_string(v) + " is not finite");
        m.positionsWorld.emplace_back(p.x, p.y, p.z);
      }
      for (unsigned f = 0; f < am->mNumFaces; ++f) {
        const aiFace& face = am->mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (int c = 0; c < 3; ++c)
          if (face.mIndices[c] >= am->mNumVertices)
            throw InputError(file, field,
                             "face " + std::to_string(f) + " indexes past the vertices");
        m.triangles.emplace_back(base + face.mIndices[0], base + face.mIndices[1],
                                 base + face.mIndices[2]);
      }
    }
    for (unsigned c = 0; c < node->mNumChildren; ++c) stack.push_back({node->mChildren[c], xf});
  }
  if (m.triangles.empty()) throw InputError(file, field, "the mesh has no triangles");
  return m;
}

}  // namespace

TriangleMesh builtinMesh(const std::string& name) {
  TriangleMesh m;
  m.name = "builtin:" + name;
  if (name == "plane") {
    m.positionsWorld = {{-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}};
    addQuad(m, 0, 3, 2, 1);  // counter-clockwise seen from +y
  } else if (name == "box") {
    for (int k = 0; k < 8; ++k)
      m.positionsWorld.emplace_back(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
    addQuad(m, 0, 2, 3, 1);  // -z
    addQuad(m, 4, 5, 7, 6);  // +z
    addQuad(m, 0, 1, 5, 4);  // -y
    addQuad(m, 2, 6, 7, 3);  // +y
    addQuad(m, 0, 4, 6, 2);  // -x
    addQuad(m, 1, 3, 7, 5);  // +x
  } else if (name == "torus") {
    const int nu = 64, nv = 32;
    const double major = 1.0, minor = 0.25;
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j) {
        double u = 2 * kPi * i / nu, v = 2 * kPi * j / nv;
        double r = major + minor * std::cos(v);
        m.positionsWorld.emplace_back(float(r * std::cos(u)), float(minor * std::sin(v)),
                                      float(r * std::sin(u)));
      }
    auto at = [&](int i, int j) { return uint32_t((i % nu) * nv + (j % nv)); };
    for (int i = 0; i < nu; ++i)
      for (int j = 0; j < nv; ++j)
        addQuad(m, at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
  } else {
    throw InputError(m.name, "meshes.builtin", "unknown built-in mesh");
  }
  return m;
}

glm::dmat4 worldFromObject(const MeshDesc& d) {
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), d.translate);
  m = glm::rotate(m, glm::radians(d.rotateDeg.z), glm::dvec3(0, 0, 1));
  m = glm::rotate(m, glm::radians(d.rotateDeg.y), glm::dvec3(0, 1, 0));
  m = glm::rotate(m, glm::radians(d.rotateDeg.x), glm::dvec3(1, 0, 0));
  return glm::scale(m, d.scale);
}

std::vector<TriangleMesh> loadMeshes(const std::vector<MeshDesc>& descs,
                                     const std::string& sceneSource) {
  std::vector<TriangleMesh> meshes;
  for (size_t i = 0; i < descs.size(); ++i) {
    const MeshDesc& d = descs[i];
    const std::string field = "meshes[" + std::to_string(i) + "]";
    TriangleMesh m =
        d.builtin.empty() ? readMeshFile(d.file, field + ".file") : builtinMesh(d.builtin);
    if (!d.builtin.empty()) m.name = sceneSource + " " + field;
    const glm::dmat4 xf = worldFromObject(d);
    for (auto& p : m.positionsWorld) p = glm::vec3(xf * glm::dvec4(glm::dvec3(p), 1.0));
    m.color = glm::vec3(d.color);
    meshes.push_back(std::move(m));
  }
  return meshes;
}

}  // namespace vs
