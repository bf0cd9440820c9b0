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

bool isAsciiDigit(char c) { return c >= '0' && c <= '9'; }

// An element or property name: a word that does not start with a digit.
bool isPlyName(const std::string& name) { return !name.empty() && !isAsciiDigit(name[0]); }

// A byte no PLY header line holds: a control character other than the tab.
bool isHeaderControl(char c) {
  const auto u = static_cast<unsigned char>(c);
  return (u < 0x20 && c != '\t') || u == 0x7f;
}

void checkPlyStructure(const std::string& file, const std::string& field) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file, field, "cannot open the file");
  auto fail = [&](const std::string& msg) { failPly(file, field, msg); };
  auto typeSize = [&](const std::string& t) -> int {
    static const std::pair<const char*, int> sizes[] = {
        {"char", 1},  {"uchar", 1},   {"int8", 1},   {"uint8", 1},  {"short", 2}, {"ushort", 2},
        {"int16", 2}, {"uint16", 2},  {"int", 4},    {"uint", 4},   {"int32", 4}, {"uint32", 4},
        {"float", 4}, {"float32", 4}, {"double", 8}, {"float64", 8}};
    for (const auto& [n, b] : sizes)
      if (t == n) return b;
    failPly(file, field, "unknown property type '" + t + "'");
  };
  struct Property {
    int size = 0, countSize = 0;  // countSize > 0: a list with counts of that size
    bool isFloat = false;
    std::string name;
  };
  struct Element {
    std::string name;
    uint64_t count = 0;
    std::vector<Property> props;
  };
  // Step 1: the header.
  std::string line, format;
  std::vector<Element> elements;
  size_t headerBytes = 0;
  for (int n = 0;; ++n) {
    if (!std::getline(in, line) || headerBytes > 65536) fail("no end_header in the first 64 KB");
    headerBytes += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    // Header lines are text: the stream below splits words at '\v' and '\f' as well, assimp
    // does not, and it hunts past an "end_header\v" line for ever.
    if (std::any_of(line.begin(), line.end(), isHeaderControl))
      fail("a control character in header line " + std::to_string(n + 1));
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (n == 0) {
      if (key != "ply") fail("the first line is not 'ply'");
      continue;
    }
    if (key == "end_header") break;
    if (key == "comment" || key == "obj_info" || key.empty()) continue;
    if (key == "format") {
      // Assimp reads the data by another format line than the last and leaks the mesh.
      if (!format.empty()) fail("a second format line");
      ls >> format;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        fail("unknown format '" + format + "'");
    } else if (key == "element") {
      // "element <name> <count>" and nothing else, the count in plain digits: assimp reads a
      // digit-led name as the count (1.4e9 rows from "element 555...5vertex 3" made it allocate
      // 92 GB) and stops a count at any non-digit ("1e3" is 1 row there).
      Element e;
      std::string countText, extra;
      ls >> e.name >> countText;
      const bool digits = !countText.empty() && countText.size() <= kMaxPlyCountDigits &&
                          std::all_of(countText.begin(), countText.end(), isAsciiDigit);
      if (!isPlyName(e.name) || !digits || (ls >> extra) || std::stoull(countText) > kMaxPlyRows)
        fail("bad element line '" + line + "'");
      e.count = std::stoull(countText);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) fail("a property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it;
        p.countSize = typeSize(ct);
        t = it;
      }
      p.size = typeSize(t);
      p.isFloat = t.find("float") == 0 || t == "double";
      std::string extra;
      ls >> p.name;
      if (!ls || !isPlyName(p.name) || (ls >> extra)) fail("bad property line '" + line + "'");
      elements.back().props.push_back(p);
    } else {
      fail("unknown header line '" + line + "'");
    }
  }
  if (format.empty()) fail("no format line");
  uint64_t vertices = 0;
  for (const auto& e : elements)
    if (e.name == "vertex") vertices = e.count;
  // Step 2: every row of every element.
  const bool ascii = format == "ascii";
  const bool swap = format == "binary_big_endian";
  auto readBinary = [&](int size, bool isFloat) -> double {
    unsigned char b[8] = {};
    if (!in.read(reinterpret_cast<char*>(b), size)) fail("the file ends inside its data");
    if (swap)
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
  };
  // ASCII rows as assimp reads them: one row a line (blank lines between rows skipped), words
  // split at spaces and tabs. Assimp aborts on a row spread over lines or split at another
  // control character, so each row must be one line holding exactly its properties' values.
  std::vector<std::string> words;
  size_t wordsUsed = 0;
  auto nextAsciiRow = [&]() {
    words.clear();
    wordsUsed = 0;
    std::string text;
    while (words.empty()) {
      if (!std::getline(in, text)) fail("the file ends inside its data");
      if (!text.empty() && text.back() == '\r') text.pop_back();
      if (std::any_of(text.begin(), text.end(), isHeaderControl))
        fail("a control character in the data");
      std::istringstream ws(text);  // the line has no '\v' or '\f' left to split at
      for (std::string w; ws >> w;) words.push_back(w);
    }
  };
  auto readAscii = [&]() -> double {
    if (wordsUsed == words.size()) fail("a row ends before its last property");
    const std::string& tok = words[wordsUsed++];
    double v;
    auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || ptr != tok.data() + tok.size()) fail("'" + tok + "' is not a number");
    return v;
  };
  for (const auto& e : elements)
    for (uint64_t r = 0; r < e.count; ++r) {
      if (ascii && !e.props.empty()) nextAsciiRow();
      for (const auto& p : e.props) {
        if (p.countSize == 0) {
          ascii ? readAscii() : readBinary(p.size, p.isFloat);
          continue;
        }
        double count = ascii ? readAscii() : readBinary(p.countSize, false);
        if (count < 0 || count > 1024 || count != std::floor(count))
          fail("list length " + std::to_string(count) + " in element '" + e.name + "'");
        // Assimp's triangulation asserts (and aborts) on a face whose index list is empty.
        const bool indices =
            e.name == "face" && (p.name == "vertex_indices" || p.name == "vertex_index");
        if (indices && count == 0) fail("face " + std::to_string(r) + " has no vertex indices");
        for (int k = 0; k < int(count); ++k) {
          double v = ascii ? readAscii() : readBinary(p.size, p.isFloat);
          // Written so that a NaN index (a float list, or "nan" in ASCII) fails too.
          if (e.name == "face" && !(v >= 0 && v < double(vertices)))
            fail("face " + std::to_string(r) + " indexes past the " + std::to_string(vertices) +
                 " vertices");
        }
      }
      if (ascii && wordsUsed != words.size())
        fail("row " + std::to_string(r) + " of element '" + e.name + "' has " +
             std::to_string(words.size()) + " values, its properties take " +
             std::to_string(wordsUsed));
    }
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
