#include "scene/scene.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "scene/builtin_scenes.h"
#include "base/error.h"
#include "volume/preintegrated_table.h"
#include "techniques/technique_table.h"

namespace vs {
namespace {

using nlohmann::json;

std::string typeName(const json& j) { return j.type_name(); }

// Reads one JSON object strictly: typed getters with range checks, and finish() rejects any key
// no getter asked for, so a misspelt field is an error rather than a silent default.
class Reader {
 public:
  Reader(const json& obj, std::string path, const std::string& file)
      : obj_(obj), path_(std::move(path)), file_(file) {
    if (!obj_.is_object()) fail("", "expected an object, got " + typeName(obj_));
  }

  std::string field(const std::string& key) const {
    return path_.empty() ? key : path_ + "." + key;
  }
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    throw InputError(file_, key.empty() ? path_ : field(key), msg);
  }
  bool has(const std::string& key) {
    seen_.insert(key);
    return obj_.contains(key) && !obj_.at(key).is_null();
  }
  const json& raw(const std::string& key) {
    seen_.insert(key);
    return obj_.at(key);
  }

  double number(const std::string& key, double def, double lo, double hi, bool loOpen = false) {
    if (!has(key)) return def;
    return checkNumber(key, obj_.at(key), lo, hi, loOpen);
  }
  std::optional<double> optNumber(const std::string& key, double lo, double hi, bool loOpen) {
    if (!has(key)) return std::nullopt;
    return checkNumber(key, obj_.at(key), lo, hi, loOpen);
  }
  int integer(const std::string& key, int def, int lo, int hi) {
    if (!has(key)) return def;
    const json& v = obj_.at(key);
    if (!v.is_number_integer() &&
        !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
      fail(key, "expected an integer, got " + describe(v));
    double d = v.get<double>();
    if (d < lo || d > hi)
      fail(key, "value " + describe(v) + " is out of range [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
    return int(d);
  }
  bool boolean(const std::string& key, bool def) {
    if (!has(key)) return def;
    const json& v = obj_.at(key);
    if (!v.is_boolean()) fail(key, "expected true or false, got " + describe(v));
    return v.get<bool>();
  }
  std::string string(const std::string& key, const std::string& def,
                     const std::vector<std::string>& allowed = {}) {
    if (!has(key)) return def;
    const json& v = obj_.at(key);
    if (!v.is_string()) fail(key, "expected a string, got " + describe(v));
    std::string s = v.get<std::string>();
    if (!allowed.empty() && std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      fail(key, "'" + s + "' is not one of: " + list);
    }
    return s;
  }
  template <int N>
  glm::vec<N, double> vector(const std::string& key, glm::vec<N, double> def, double lo, double hi,
                             bool loOpen = false) {
    if (!has(key)) return def;
    return checkVector<N>(key, obj_.at(key), lo, hi, loOpen);
  }
  template <int N>
  std::optional<glm::vec<N, double>> optVector(const std::string& key, double lo, double hi,
                                               bool loOpen = false) {
    if (!has(key)) return std::nullopt;
    return checkVector<N>(key, obj_.at(key), lo, hi, loOpen);
  }

  void finish() const {
    for (auto it = obj_.begin(); it != obj_.end(); ++it)
      if (!seen_.count(it.key())) fail(it.key(), "unknown key");
  }

  const json& object() const { return obj_; }
  const std::string& file() const { return file_; }

 private:
  static std::string describe(const json& v) {
    if (v.is_string()) return "string \"" + v.get<std::string>() + "\"";
    if (v.is_number()) return v.dump();
    return typeName(v);
  }
  double checkNumber(const std::string& key, const json& v, double lo, double hi, bool loOpen) {
    if (!v.is_number()) fail(key, "expected a number, got " + describe(v));
    double d = v.get<double>();
    if (!std::isfinite(d) || d < lo || d > hi || (loOpen && d == lo)) {
      std::ostringstream os;
      os << "value " << d << " is out of range " << (loOpen ? "(" : "[") << lo << ", " << hi << "]";
      fail(key, os.str());
    }
    return d;
  }
  template <int N>
  glm::vec<N, double> checkVector(const std::string& key, const json& v, double lo, double hi,
                                  bool loOpen) {
    if (!v.is_array() || v.size() != size_t(N))
      fail(key, "expected an array of " + std::to_string(N) + " numbers, got " + describe(v));
    glm::vec<N, double> out;
    for (int i = 0; i < N; ++i) {
      if (!v[size_t(i)].is_number())
        fail(key,
             "element " + std::to_string(i) + ": expected a number, got " + describe(v[size_t(i)]));
      out[i] = v[size_t(i)].get<double>();
      if (out[i] < lo || out[i] > hi || (loOpen && out[i] == lo)) {
        std::ostringstream os;
        os << "element " << i << " = " << out[i] << " is out of range " << (loOpen ? "(" : "[")
           << lo << ", " << hi << "]";
        fail(key, os.str());
      }
    }
    return out;
  }

  const json& obj_;
  std::string path_;
  const std::string& file_;
  std::set<std::string> seen_;
};

constexpr double kHuge = 1e30;

std::string resolvePath(const std::string& file, const std::string& sceneFile) {
  namespace fs = std::filesystem;
  if (file.empty() || fs::path(file).is_absolute() || sceneFile.rfind("builtin:", 0) == 0)
    return file;
  fs::path base = fs::path(sceneFile).parent_path();
  return (base / file).lexically_normal().string();
}

VolumeDesc parseVolume(Reader r) {
  VolumeDesc d;
  VolumeSource& s = d.source;
  s.sceneFile = r.file();
  s.builtin = r.string("builtin", "");
  s.file = resolvePath(r.string("file", ""), r.file());
  if (s.builtin.empty() == s.file.empty())
    r.fail("", "give exactly one of \"file\" and \"builtin\"");
  if (!s.builtin.empty() && !isBuiltinVolume(s.builtin)) {
    std::string list;
    for (const auto& n : builtinVolumeNames()) list += (list.empty() ? "" : ", ") + n;
    r.fail("builtin", "unknown built-in volume '" + s.builtin + "' (known: " + list + ")");
  }
  s.format = r.string("format", "auto", {"auto", "vdb", "raw", "dat", "nrrd"});
  s.grid = r.string("grid", "");
  // Absent: 0, the raw file's name gives them.
  glm::dvec3 dims = r.vector<3>("dims", glm::dvec3(0), 1, kMaxVolumeAxis);
  for (int a = 0; a < 3; ++a)
    if (dims[a] != std::floor(dims[a])) r.fail("dims", "expected integer dimensions");
  s.dims = ivec3(dims);
  s.type = r.string("type", "", {"uint8", "uint16", "float32"});
  s.endian = r.string("endian", "little", {"little", "big"});
  d.spacing = r.optVector<3>("spacing", 0, kHuge, true);
  d.window = r.optVector<2>("window", -kHuge, kHuge);
  if (d.window && !((*d.window).x < (*d.window).y))
    r.fail("window", "window must be [low, high] with low < high");
  r.finish();
  return d;
}

// Transparent below 0.2, then a white ramp to opaque at 1 (README: transfer_function.keys).
std::vector<TransferKey> defaultTransferKeys() {
  return {{0.0, {1, 1, 1, 0}}, {0.2, {1, 1, 1, 0}}, {1.0, {1, 1, 1, 1}}};
}

TransferFunction parseTransfer(Reader r) {
  TransferFunction tf;
  tf.tableSize = r.integer("table_size", 256, 2, 65536);
  tf.preintegrated = r.boolean("preintegrated", tf.preintegrated);
  if (tf.preintegrated && tf.tableSize > kMaxPreintegratedTableSize)
    r.fail("table_size", "with preintegrated: true at most " +
                             std::to_string(kMaxPreintegratedTableSize) +
                             " (the pre-integrated table is table_size^2 entries)");
  // An object without keys (`--set transfer_function.preintegrated=true` on a scene that
  // names no transfer function) keeps the default keys.
  if (!r.has("keys")) {
    tf.keys = defaultTransferKeys();
    r.finish();
    return tf;
  }
  const json& keys = r.raw("keys");
  std::string keysField = r.field("keys");
  if (!keys.is_array() || keys.empty())
    throw InputError(r.file(), keysField, "expected a non-empty array of keys");
  for (size_t i = 0; i < keys.size(); ++i) {
    std::string kf = keysField + "[" + std::to_string(i) + "]";
    TransferKey k;
    if (keys[i].is_array()) {
      // Compact form: [intensity, r, g, b, a].
      if (keys[i].size() != 5) throw InputError(r.file(), kf, "expected [intensity, r, g, b, a]");
      double v[5];
      for (size_t c = 0; c < 5; ++c) {
        if (!keys[i][c].is_number()) throw InputError(r.file(), kf, "expected numbers");
        v[c] = keys[i][c].get<double>();
        if (v[c] < 0 || v[c] > 1) throw InputError(r.file(), kf, "values must lie in [0, 1]");
      }
      k.intensity = v[0];
      k.rgba = glm::dvec4(v[1], v[2], v[3], v[4]);
    } else {
      Reader kr(keys[i], kf, r.file());
      k.intensity = kr.number("intensity", 0, 0, 1);
      if (!kr.has("intensity")) kr.fail("intensity", "missing");
      glm::dvec3 c = kr.vector<3>("color", glm::dvec3(1.0), 0, 1);
      k.rgba = glm::dvec4(c, kr.number("alpha", 0, 0, 1));
      kr.finish();
    }
    if (!tf.keys.empty() && k.intensity < tf.keys.back().intensity)
      throw InputError(r.file(), kf, "keys must be sorted by intensity");
    tf.keys.push_back(k);
  }
  r.finish();
  return tf;
}

CameraDesc parseCamera(Reader r) {
  CameraDesc c;
  c.type = r.string("type", c.type, {"perspective", "orthographic"});
  c.fovDeg = r.number("fov", c.fovDeg, 0, 179, true);
  c.orthoWidth = r.optNumber("width", 0, kHuge, true);
  c.position = r.optVector<3>("position", -kHuge, kHuge);
  c.lookAt = r.vector<3>("look_at", c.lookAt, -kHuge, kHuge);
  c.up = r.vector<3>("up", c.up, -kHuge, kHuge);
  if (glm::length(c.up) == 0) r.fail("up", "must not be the zero vector");
  if (r.has("orbit")) {
    Reader o(r.raw("orbit"), r.field("orbit"), r.file());
    c.azimuthDeg = o.number("azimuth", c.azimuthDeg, -360, 360);
    c.elevationDeg = o.number("elevation", c.elevationDeg, -89.9, 89.9);
    c.distance = o.optNumber("distance", 0, kHuge, true);
    o.finish();
    if (c.position) r.fail("orbit", "give either \"position\" or \"orbit\", not both");
  }
  if (c.position && glm::length(*c.position - c.lookAt) == 0)
    r.fail("position", "must differ from look_at");
  r.finish();
  return c;
}

LightDesc parseLight(Reader r) {
  LightDesc l;
  l.type = r.string("type", l.type, {"directional", "point"});
  l.direction = r.vector<3>("direction", l.direction, -kHuge, kHuge);
  if (!(glm::length(l.direction) > 0)) r.fail("direction", "must not be the zero vector");
  l.direction = glm::normalize(l.direction);
  l.position = r.vector<3>("position", l.position, -kHuge, kHuge);
  l.color = r.vector<3>("color", l.color, 0, kHuge);
  l.intensity = r.number("intensity", l.intensity, 0, kHuge);
  r.finish();
  return l;
}

ShadingDesc parseShading(Reader r) {
  ShadingDesc s;
  s.enabled = r.boolean("enabled", s.enabled);
  s.model = r.string("model", s.model, {"phong", "emission-absorption", "single-scattering"});
  s.anisotropy = r.number("anisotropy", s.anisotropy, -kMaxAnisotropy, kMaxAnisotropy);
  s.ambient = r.number("ambient", s.ambient, 0, 100);
  s.diffuse = r.number("diffuse", s.diffuse, 0, 100);
  s.specular = r.number("specular", s.specular, 0, 100);
  s.shininess = r.number("shininess", s.shininess, 0, 10000);
  r.finish();
  return s;
}

RenderDesc parseRender(Reader r) {
  RenderDesc d;
  d.width = r.integer("width", d.width, 1, 16384);
  d.height = r.integer("height", d.height, 1, 16384);
  if (int64_t(d.width) * d.height > (int64_t(1) << 26))
    r.fail("width", "image of " + std::to_string(d.width) + "x" + std::to_string(d.height) +
                        " pixels exceeds the limit of 2^26 pixels");
  d.stepVoxels = r.number("step", d.stepVoxels, 1e-3, 100);
  d.referenceStepVoxels = r.number("reference_step", d.referenceStepVoxels, 1e-3, 100);
  d.terminationOpacity = r.number("termination_opacity", d.terminationOpacity, 0, 1, true);
  d.exactError = r.number("exact_error", d.exactError, kMinExactError, kMaxExactError);
  d.background = r.vector<4>("background", d.background, 0, 1);
  d.emptySpaceSkipping = r.boolean("empty_space_skipping", d.emptySpaceSkipping);
  d.leaveOut = r.boolean("leave_out", d.leaveOut);
  d.tileSize = r.integer("tile_size", d.tileSize, 1, 1024);
  d.simd = r.boolean("simd", d.simd);
  r.finish();
  return d;
}

MeshDesc parseMesh(Reader r) {
  MeshDesc m;
  m.builtin = r.string("builtin", "", {"plane", "box", "torus"});
  m.file = resolvePath(r.string("file", ""), r.file());
  if (m.builtin.empty() == m.file.empty())
    r.fail("", "give exactly one of \"file\" and \"builtin\"");
  if (!m.file.empty()) {
    std::string ext = std::filesystem::path(m.file).extension().string();
    for (auto& ch : ext) ch = char(std::tolower(ch));
    if (ext != ".obj" && ext != ".ply") r.fail("file", "mesh files must be .obj or .ply");
    // The error_code form: a path the system cannot stat (too long, a loop) is bad input too.
    std::error_code ec;
    if (!std::filesystem::is_regular_file(m.file, ec))
      throw InputError(m.file, r.field("file"),
                       ec && ec != std::errc::no_such_file_or_directory
                           ? "cannot be read: " + ec.message()
                           : std::string("file not found"));
  }
  m.color = r.vector<3>("color", m.color, 0, 1);
  m.translate = r.vector<3>("translate", m.translate, -kHuge, kHuge);
  m.rotateDeg = r.vector<3>("rotate", m.rotateDeg, -360, 360);
  if (r.has("scale") && r.raw("scale").is_number()) {
    double s = r.number("scale", 1, 0, kHuge, true);
    m.scale = glm::dvec3(s);
  } else {
    m.scale = r.vector<3>("scale", m.scale, 0, kHuge, true);
  }
  r.finish();
  return m;
}

// The keys each technique takes beside `name`, from its row of kTechniques.
const std::map<std::string, std::vector<std::string>>& techniqueKeys() {
  static const std::map<std::string, std::vector<std::string>> keys = [] {
    std::map<std::string, std::vector<std::string>> out;
    for (const TechniqueInfo& row : kTechniques) {
      std::vector<std::string>& list = out[std::string(row.name)];
      std::istringstream words{std::string(row.keys)};
      for (std::string key; words >> key;) list.push_back(key);
    }
    return out;
  }();
  return keys;
}

TechniqueDesc parseTechnique(Reader r) {
  TechniqueDesc t;
  t.name = r.string("name", t.name, knownTechniques());
  const auto& allowed = techniqueKeys().at(t.name);
  for (auto it = r.object().begin(); it != r.object().end(); ++it)
    if (it.key() != "name" && std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end())
      r.fail(it.key(), "unknown key for technique '" + t.name + "'");
  t.tau = r.number("tau", t.tau, 0, 1);
  t.feelerStepVoxels = r.number("feeler_step", t.feelerStepVoxels, 1e-3, 100);
  t.offsetVoxels = r.number("offset", t.offsetVoxels, 1e-3, 100);
  t.biasVoxels = r.number("bias", t.biasVoxels, 0, 1000);
  t.pcf = r.integer("pcf", t.pcf, 1, 15);
  t.mapResolution = r.integer("resolution", t.mapResolution, 1, 8192);
  t.epsilon = r.number("epsilon", t.epsilon, 0, 1);
  t.layers = r.integer("layers", t.layers, 1, 4096);
  t.maxSegmentSamples = r.integer("max_segment_samples", t.maxSegmentSamples, 1, 1 << 20);
  t.compression =
      r.string("compression", t.compression, {"greedy", "avsm", "opacity-slices", "uncompressed"});
  t.build = r.string("build", t.build, {"feelers", "sweep"});
  t.shadowCutoff = r.number("shadow_cutoff", t.shadowCutoff, 0, 1);
  if (t.shadowCutoff > 0 && t.build == "sweep")
    r.fail("shadow_cutoff", "stops a feeler early; the sweep build has no feelers to stop");
  if (auto v = r.optVector<3>("shadow_volume_resolution", 1, 2048)) {
    for (int a = 0; a < 3; ++a)
      if ((*v)[a] != std::floor((*v)[a])) r.fail("shadow_volume_resolution", "expected integers");
    t.shadowVolumeResolution = glm::ivec3(*v);
  }
  r.finish();
  return t;
}

json toJson(glm::dvec2 v) { return json::array({v.x, v.y}); }
json toJson(glm::dvec3 v) { return json::array({v.x, v.y, v.z}); }
json toJson(glm::dvec4 v) { return json::array({v.x, v.y, v.z, v.w}); }

// Sets `value` at a dotted path, creating objects on the way; numeric segments index arrays.
void setAtPath(json& doc, const std::string& key, const json& value) {
  json* node = &doc;
  size_t start = 0;
  while (true) {
    size_t dot = key.find('.', start);
    std::string seg = key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (seg.empty()) throw InputError("<command line>", "--set " + key, "empty path segment");
    json* next = nullptr;
    if (node->is_array()) {
      size_t idx = 0;
      auto [p, ec] = std::from_chars(seg.data(), seg.data() + seg.size(), idx);
      if (ec != std::errc() || p != seg.data() + seg.size() || idx >= node->size())
        throw InputError("<command line>", "--set " + key,
                         "'" + seg + "' is not an index of the array (size " +
                             std::to_string(node->size()) + ")");
      next = &(*node)[idx];
    } else {
      if (node->is_null()) *node = json::object();
      if (!node->is_object())
        throw InputError("<command line>", "--set " + key,
                         "'" + seg + "' reaches into a " + std::string(node->type_name()));
      next = &(*node)[seg];
    }
    if (dot == std::string::npos) {
      *next = value;
      return;
    }
    node = next;
    start = dot + 1;
  }
}

constexpr const char* kMalformedJson = "malformed JSON";

// Builds the document as nlohmann's own DOM parser does, keeping the dotted path of the value
// being parsed, so that a duplicate key or a number out of a double's range is an error naming
// its field (nlohmann keeps the last of duplicate keys, and a number that overflows ends its
// parse with an out_of_range exception that names no field).
class StrictSax {
 public:
  using Dom = nlohmann::detail::json_sax_dom_parser<json>;
  StrictSax(json& root, std::string file, std::string prefix)
      : dom_(root), file_(std::move(file)), prefix_(std::move(prefix)) {}

  bool null() { return value() && dom_.null(); }
  bool boolean(bool v) { return value() && dom_.boolean(v); }
  bool number_integer(json::number_integer_t v) { return value() && dom_.number_integer(v); }
  bool number_unsigned(json::number_unsigned_t v) { return value() && dom_.number_unsigned(v); }
  bool number_float(json::number_float_t v, const json::string_t& s) {
    return value() && dom_.number_float(v, s);
  }
  bool string(json::string_t& v) { return value() && dom_.string(v); }
  bool binary(json::binary_t& v) { return value() && dom_.binary(v); }
  bool start_object(std::size_t n) {
    value();
    frames_.push_back({false, 0, {}, {}});
    return dom_.start_object(n);
  }
  bool key(json::string_t& k) {
    Frame& f = frames_.back();
    f.key = k;
    if (!f.keys.insert(k).second) throw InputError(file_, path(), "duplicate key");
    return dom_.key(k);
  }
  bool end_object() {
    frames_.pop_back();
    return dom_.end_object();
  }
  bool start_array(std::size_t n) {
    value();
    frames_.push_back({true, 0, {}, {}});
    return dom_.start_array(n);
  }
  bool end_array() {
    frames_.pop_back();
    return dom_.end_array();
  }
  bool parse_error(std::size_t, const std::string& token, const nlohmann::detail::exception& e) {
    if (e.id == kNumberOverflowId)
      throw InputError(file_, path(true),
                       "the number " + token + " is out of the range of a double (about 1.8e308)");
    throw InputError(file_, "", std::string(kMalformedJson) + ": " + e.what());
  }

 private:
  // nlohmann's out_of_range.406: "number overflow parsing".
  static constexpr int kNumberOverflowId = 406;
  struct Frame {
    bool array;
    size_t next;  // arrays: the index of the next element
    std::string key;
    std::set<std::string> keys;
  };
  // Called for each value before it is stored: advances the enclosing array's index.
  bool value() {
    if (!frames_.empty() && frames_.back().array) ++frames_.back().next;
    return true;
  }
  // The dotted path of the value being parsed: "render.width", "meshes[1].scale". A pending
  // value (one that failed to parse) is not yet counted in its array's index.
  std::string path(bool pending = false) const {
    std::string out = prefix_;
    for (size_t i = 0; i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      if (f.array) {
        const bool counted = !(pending && i + 1 == frames_.size());
        out += "[" + std::to_string(counted && f.next > 0 ? f.next - 1 : f.next) + "]";
      } else {
        out += (out.empty() ? "" : ".") + f.key;
      }
    }
    return out;
  }
  Dom dom_;
  std::string file_, prefix_;
  std::vector<Frame> frames_;
};

}  // namespace

bool isMalformedJson(const InputError& e) { return e.message().rfind(kMalformedJson, 0) == 0; }

json parseJsonStrict(const std::string& text, const std::string& file, const std::string& prefix) {
  json root;
  StrictSax sax(root, file, prefix);
  json::sax_parse(text, &sax);
  return root;
}

json readJsonFile(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path, "", "is a directory, not a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (!fs::exists(path, ec)) throw InputError(path, "", "file not found");
    throw InputError(path, "", "cannot be read");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, "", "cannot be read");
  return parseJsonStrict(ss.str(), path);
}

const std::vector<std::string>& knownTechniques() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out;
    for (const TechniqueInfo& row : kTechniques) out.emplace_back(row.name);
    return out;
  }();
  return names;
}

bool techniqueTakes(const std::string& name, const std::string& key) {
  auto it = techniqueKeys().find(name);
  return it != techniqueKeys().end() &&
         std::find(it->second.begin(), it->second.end(), key) != it->second.end();
}

Override parseOverride(const std::string& text) {
  size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError("<command line>", "--set " + text, "expected key=value");
  return {text.substr(0, eq), text.substr(eq + 1)};
}

// Scene files are UTF-8 JSON; an override that is not UTF-8 would become a string the scene
// cannot print back (nlohmann's dump() refuses it).
static void checkUtf8(const Override& o) {
  for (const std::string* text : {&o.key, &o.value}) {
    try {
      (void)json(*text).dump();
    } catch (const json::type_error&) {
      throw InputError("<command line>", "--set " + o.key, "not valid UTF-8");
    }
  }
}

// `--set key=value`: the value as JSON, else a comma-separated list of numbers, else a string.
// A duplicate key or a number that overflows a double is an error naming the flag, not a
// string.
static json overrideValue(const Override& o) {
  const std::string field = "--set " + o.key;
  const auto tryParse = [&](const std::string& text) -> std::optional<json> {
    try {
      return parseJsonStrict(text, "<command line>", field);
    } catch (const InputError& e) {
      if (isMalformedJson(e)) return std::nullopt;
      throw;
    }
  };
  if (auto j = tryParse(o.value)) return *j;
  if (o.value.find(',') != std::string::npos) {
    json arr = json::array();
    std::stringstream ss(o.value);
    std::string item;
    bool allNumbers = true;
    while (std::getline(ss, item, ',')) {
      std::optional<json> n = tryParse(item);
      if (!n || !n->is_number()) allNumbers = false;
      if (n) arr.push_back(*n);
    }
    if (allNumbers) return arr;
  }
  return o.value;
}

// A built-in's own technique parameters (synthetic's resolution, cloud's tau, mixed's epsilon)
// belong to its default technique: when an override names another technique, those it does not
// take are dropped, so `--set technique.name=none` stays valid. An override's own keys are still
// checked.
void dropBuiltinTechniqueKeys(json& doc, const std::vector<Override>& overrides) {
  if (!doc.contains("technique")) return;
  json& t = doc["technique"];
  std::string name = t.value("name", std::string("none"));
  for (const Override& o : overrides)
    if (o.key == "technique.name") {
      const json v = overrideValue(o);
      if (v.is_string()) name = v.get<std::string>();
    }
  if (!techniqueKeys().count(name)) return;  // parseTechnique names the unknown technique
  for (auto it = t.begin(); it != t.end();)
    it = it.key() != "name" && !techniqueTakes(name, it.key()) ? t.erase(it) : std::next(it);
}

Scene loadScene(const std::string& nameOrPath, const std::vector<Override>& overrides) {
  json doc;
  if (nameOrPath.rfind("builtin:", 0) == 0) {
    doc = builtinSceneJson(nameOrPath.substr(8));
    dropBuiltinTechniqueKeys(doc, overrides);
  } else {
    doc = readJsonFile(nameOrPath);
  }
  if (!doc.is_object()) throw InputError(nameOrPath, "", "a scene must be a JSON object");
  for (const Override& o : overrides) {
    checkUtf8(o);
    setAtPath(doc, o.key, overrideValue(o));
  }
  return parseScene(doc, nameOrPath);
}

Scene parseScene(const json& doc, const std::string& sourceName) {
  Scene s;
  s.sourceName = sourceName;
  Reader top(doc, "", s.sourceName);
  if (!top.has("volume")) top.fail("volume", "missing: a scene needs a volume");
  s.volume = parseVolume(Reader(top.raw("volume"), "volume", s.sourceName));
  if (top.has("transfer_function")) {
    s.transfer =
        parseTransfer(Reader(top.raw("transfer_function"), "transfer_function", s.sourceName));
  } else {
    s.transfer.keys = defaultTransferKeys();
  }
  if (top.has("camera")) s.camera = parseCamera(Reader(top.raw("camera"), "camera", s.sourceName));
  if (top.has("light")) s.light = parseLight(Reader(top.raw("light"), "light", s.sourceName));
  s.light.direction = glm::normalize(s.light.direction);
  if (top.has("shading"))
    s.shading = parseShading(Reader(top.raw("shading"), "shading", s.sourceName));
  if (top.has("render")) s.render = parseRender(Reader(top.raw("render"), "render", s.sourceName));
  if (top.has("meshes")) {
    const json& arr = top.raw("meshes");
    if (!arr.is_array()) top.fail("meshes", "expected an array of meshes");
    for (size_t i = 0; i < arr.size(); ++i)
      s.meshes.push_back(
          parseMesh(Reader(arr[i], "meshes[" + std::to_string(i) + "]", s.sourceName)));
  }
  if (top.has("technique"))
    s.technique = parseTechnique(Reader(top.raw("technique"), "technique", s.sourceName));
  top.has("parity");  // tolerances of `volshadow parity`, read by gpu/parity.cpp
  top.finish();
  return s;
}

json sceneToJson(const Scene& s) {
  json j;
  const VolumeSource& src = s.volume.source;
  json v;
  if (!src.builtin.empty()) v["builtin"] = src.builtin;
  if (!src.file.empty()) v["file"] = src.file;
  v["format"] = src.format;
  if (!src.grid.empty()) v["grid"] = src.grid;
  if (src.dims != ivec3(0)) v["dims"] = {src.dims.x, src.dims.y, src.dims.z};
  if (!src.type.empty()) v["type"] = src.type;
  v["endian"] = src.endian;
  v["spacing"] = s.volume.spacing ? toJson(*s.volume.spacing) : json("from file, else [1,1,1]");
  v["window"] =
      s.volume.window ? toJson(*s.volume.window) : json("type range, or data range for float");
  j["volume"] = v;
  json keys = json::array();
  for (const auto& k : s.transfer.keys)
    keys.push_back(
        {{"intensity", k.intensity}, {"color", toJson(glm::dvec3(k.rgba))}, {"alpha", k.rgba.a}});
  j["transfer_function"] = {{"table_size", s.transfer.tableSize},
                            {"preintegrated", s.transfer.preintegrated},
                            {"keys", keys}};
  json cam = {{"type", s.camera.type},
              {"fov", s.camera.fovDeg},
              {"up", toJson(s.camera.up)},
              {"look_at", toJson(s.camera.lookAt)}};
  if (s.camera.orthoWidth) cam["width"] = *s.camera.orthoWidth;
  if (s.camera.position) {
    cam["position"] = toJson(*s.camera.position);
  } else {
    cam["orbit"] = {{"azimuth", s.camera.azimuthDeg}, {"elevation", s.camera.elevationDeg}};
    if (s.camera.distance) cam["orbit"]["distance"] = *s.camera.distance;
  }
  j["camera"] = cam;
  j["light"] = {{"type", s.light.type},
                {"direction", toJson(s.light.direction)},
                {"position", toJson(s.light.position)},
                {"color", toJson(s.light.color)},
                {"intensity", s.light.intensity}};
  j["shading"] = {{"enabled", s.shading.enabled},       {"model", s.shading.model},
                  {"anisotropy", s.shading.anisotropy}, {"ambient", s.shading.ambient},
                  {"diffuse", s.shading.diffuse},       {"specular", s.shading.specular},
                  {"shininess", s.shading.shininess}};
  j["render"] = {{"width", s.render.width},
                 {"height", s.render.height},
                 {"step", s.render.stepVoxels},
                 {"reference_step", s.render.referenceStepVoxels},
                 {"termination_opacity", s.render.terminationOpacity},
                 {"exact_error", s.render.exactError},
                 {"background", toJson(s.render.background)},
                 {"empty_space_skipping", s.render.emptySpaceSkipping},
                 {"leave_out", s.render.leaveOut},
                 {"tile_size", s.render.tileSize},
                 {"simd", s.render.simd}};
  json meshes = json::array();
  for (const auto& m : s.meshes) {
    json mj = {{"color", toJson(m.color)},
               {"translate", toJson(m.translate)},
               {"rotate", toJson(m.rotateDeg)},
               {"scale", toJson(m.scale)}};
    if (!m.builtin.empty()) mj["builtin"] = m.builtin;
    if (!m.file.empty()) mj["file"] = m.file;
    meshes.push_back(mj);
  }
  j["meshes"] = meshes;
  const TechniqueDesc& td = s.technique;
  json t = {{"name", td.name}};
  const json all = {{"tau", td.tau},
                    {"feeler_step", td.feelerStepVoxels},
                    {"offset", td.offsetVoxels},
                    {"bias", td.biasVoxels},
                    {"pcf", td.pcf},
                    {"resolution", td.mapResolution},
                    {"epsilon", td.epsilon},
                    {"layers", td.layers},
                    {"max_segment_samples", td.maxSegmentSamples},
                    {"compression", td.compression},
                    {"build", td.build},
                    {"shadow_cutoff", td.shadowCutoff},
                    {"shadow_volume_resolution",
                     td.shadowVolumeResolution
                         ? json::array({td.shadowVolumeResolution->x, td.shadowVolumeResolution->y,
                                        td.shadowVolumeResolution->z})
                         : json("volume dims")}};
  for (const auto& k : techniqueKeys().at(td.name)) t[k] = all[k];
  j["technique"] = t;
  return j;
}

}  // namespace vs
