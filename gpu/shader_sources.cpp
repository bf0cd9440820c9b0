#include "shader_sources.h"

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string_view>

#include "base/error.h"
#include "scene/scene.h"
#include "shader_interface.h"

namespace vs::gpu {
namespace {

// The texts read by useShaderDirectory, and the file table pointing into them.
struct ShaderOverride {
  std::vector<std::string> texts;
  std::vector<ShaderFile> files;
};
ShaderOverride& shaderOverride() {
  static ShaderOverride o;
  return o;
}

// The files a stage reads, in order. The technique and pass files are all included: the
// defines of the preamble select what each pass compiles.
std::vector<std::string> stageFiles(ShaderPass pass, ShaderStage stage) {
  const bool meshPass = pass == ShaderPass::MeshCamera || pass == ShaderPass::MeshLight;
  if (stage == ShaderStage::Vertex) {
    if (pass == ShaderPass::MeshCamera) return {"mesh.glsl"};
    return {pass == ShaderPass::Raycast ? "box.vert.glsl" : "fullscreen.vert.glsl"};
  }
  if (meshPass) return {"common.glsl", "light_space.glsl", "mesh.glsl"};
  return {"common.glsl",        "light_space.glsl",         "mesh.glsl",
          "shadow_rays.glsl",   "shadow_map.glsl",          "deep_shadow_map.glsl",
          "shadow_volume.glsl", "shadow_volume_sweep.glsl", "raycaster.glsl"};
}

int fileNumber(const std::string& name) {
  const auto& files = shaderFiles();
  for (size_t i = 0; i < files.size(); ++i)
    if (name == files[i].name) return int(i) + 1;
  return 0;
}

std::string formatConstant(const char* type, const char* name, double value, bool isInt) {
  char buf[160];
  if (isInt)
    std::snprintf(buf, sizeof buf, "const %s %s = %d;\n", type, name, int(value));
  else
    std::snprintf(buf, sizeof buf, "const %s %s = %.9g;\n", type, name, value);
  return buf;
}

const char* passDefine(ShaderPass p) {
  switch (p) {
    case ShaderPass::Raycast:
      return "VS_PASS_RAYCAST";
    case ShaderPass::ShadowMap:
      return "VS_PASS_SHADOW_MAP";
    case ShaderPass::DeepShadowMap:
      return "VS_PASS_DEEP_SHADOW_MAP";
    case ShaderPass::ShadowVolume:
      return "VS_PASS_SHADOW_VOLUME";
    case ShaderPass::ShadowVolumeSweep:
      return "VS_PASS_SHADOW_VOLUME_SWEEP";
    case ShaderPass::ShadowVolumeGather:
      return "VS_PASS_SHADOW_VOLUME_GATHER";
    case ShaderPass::MeshCamera:
      return "VS_PASS_MESH_CAMERA";
    case ShaderPass::MeshLight:
      return "VS_PASS_MESH_LIGHT";
  }
  return "";
}

// Every lookup, in the enum's order; lookupName's switch names each (-Werror=switch).
constexpr ShadowLookup kLookups[] = {ShadowLookup::One, ShadowLookup::FeelerOpaque,
                                     ShadowLookup::FeelerTransmittance, ShadowLookup::ShadowMap,
                                     ShadowLookup::DeepShadowMap};

std::string_view lookupName(ShadowLookup l) {
  switch (l) {
    case ShadowLookup::One:
      return "one";
    case ShadowLookup::FeelerOpaque:
      return "feeler-opaque";
    case ShadowLookup::FeelerTransmittance:
      return "feeler-transmittance";
    case ShadowLookup::ShadowMap:
      return "shadow-map";
    case ShadowLookup::DeepShadowMap:
      return "deep-shadow-map";
  }
  return "";
}

// "deep-shadow-map" -> "DEEP_SHADOW_MAP".
std::string macroName(std::string_view name) {
  std::string macro(name);
  for (char& c : macro) c = c == '-' ? '_' : char(std::toupper(static_cast<unsigned char>(c)));
  return macro;
}

const char* faultDefine(ShaderFault f) {
  switch (f) {
    case ShaderFault::None:
      return nullptr;
    case ShaderFault::NoOpacityCorrection:
      return "VS_FAULT_NO_OPACITY_CORRECTION";
    case ShaderFault::DeepShadowLayerOffByOne:
      return "VS_FAULT_DEEP_SHADOW_LAYER_OFF_BY_ONE";
    case ShaderFault::PcfShifted:
      return "VS_FAULT_PCF_SHIFTED";
    case ShaderFault::FrameBlockSwapped:
      return "VS_FAULT_FRAME_BLOCK_SWAPPED";
    case ShaderFault::PixelLocalError:
      return "VS_FAULT_PIXEL_LOCAL_ERROR";
  }
  return nullptr;
}

std::string preamble(const ProgramVariant& v, ShaderStage stage) {
  std::string s = "#version 450 core\n";
  if (stage != ShaderStage::Vertex) s += "precision highp float;\nprecision highp int;\n";
  s += std::string("#define ") + passDefine(v.pass) + "\n";
  if (stage == ShaderStage::Compute) s += "#define VS_STAGE_COMPUTE\n";
  if (stage == ShaderStage::Vertex) s += "#define VS_STAGE_VERTEX\n";
  // Techniques by number; the enum's values, so a new technique cannot desynchronize them.
  for (const TechniqueInfo& row : kTechniques)
    s += "#define VS_T_" + macroName(row.name) + " " + std::to_string(int(row.technique)) + "\n";
  s += "#define VS_TECHNIQUE " + std::to_string(int(v.technique)) + "\n";
  // The technique's row: the shaders select their branches by it, not by technique.
  for (ShadowLookup l : kLookups)
    s += "#define VS_L_" + macroName(lookupName(l)) + " " + std::to_string(int(l)) + "\n";
  const TechniqueInfo& row = techniqueInfo(v.technique);
  s += "#define VS_LOOKUP " + std::to_string(int(row.lookup)) + "\n";
  s += std::string("#define VS_CACHED ") + (row.cached ? "1" : "0") + "\n";
  if (v.trace) s += "#define VS_TRACE\n";
  if (const char* f = faultDefine(v.fault)) s += std::string("#define ") + f + "\n";
  s += "#define VS_MAX_TRACE_RECORDS " + std::to_string(kMaxTraceRecords) + "\n";
  // The shared constants, with the C++ values.
#define VS_CONSTANT(type, name, value) \
  s += formatConstant(#type, #name, double(value), std::string(#type) == "int");
  VS_SHADER_CONSTANTS(VS_CONSTANT)
#undef VS_CONSTANT
  // The uniform block, generated from the C++ struct's member list.
  std::vector<std::string> members;
#define VS_BLOCK_DECL(ctype, gltype, name) members.push_back("  " #gltype " " #name ";\n");
  VS_FRAME_BLOCK(VS_BLOCK_DECL)
#undef VS_BLOCK_DECL
  if (v.fault == ShaderFault::FrameBlockSwapped) std::swap(members[0], members[1]);
  s += "layout(std140, binding = 0) uniform Frame {\n";
  for (const std::string& m : members) s += m;
  s += "};\n";
  return s;
}

}  // namespace

const std::vector<ShaderFile>& shaderFiles() {
  const ShaderOverride& o = shaderOverride();
  return o.files.empty() ? embeddedShaderFiles() : o.files;
}

void useShaderDirectory(const std::string& dir) {
  ShaderOverride o;
  for (const ShaderFile& f : embeddedShaderFiles()) {
    const std::string path = (std::filesystem::path(dir) / f.name).string();
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "--shader-dir", "cannot read the shader file");
    std::ostringstream text;
    text << in.rdbuf();
    o.texts.push_back(text.str());
  }
  for (size_t i = 0; i < o.texts.size(); ++i)
    o.files.push_back({embeddedShaderFiles()[i].name, o.texts[i].c_str()});
  shaderOverride() = std::move(o);
}

void useEmbeddedShaders() { shaderOverride() = ShaderOverride{}; }

std::string techniqueName(Technique t) { return std::string(techniqueInfo(t).name); }

std::vector<ShaderStage> passStages(ShaderPass pass) {
  if (pass == ShaderPass::ShadowVolume || pass == ShaderPass::ShadowVolumeSweep ||
      pass == ShaderPass::ShadowVolumeGather)
    return {ShaderStage::Compute};
  return {ShaderStage::Vertex, ShaderStage::Fragment};
}

std::string assembleStage(const ProgramVariant& v, ShaderStage stage) {
  std::string s = preamble(v, stage);
  for (const std::string& name : stageFiles(v.pass, stage)) {
    int n = fileNumber(name);
    s += "#line 1 " + std::to_string(n) + "\n";
    s += shaderFiles()[size_t(n - 1)].text;
    s += "\n";
  }
  return s;
}

std::string variantName(const ProgramVariant& v) {
  std::string s;
  switch (v.pass) {
    case ShaderPass::Raycast:
      s = "raycast";
      break;
    case ShaderPass::ShadowMap:
      s = "shadow-map-pass";
      break;
    case ShaderPass::DeepShadowMap:
      s = "deep-shadow-map-pass";
      break;
    case ShaderPass::ShadowVolume:
      s = "shadow-volume-pass";
      break;
    case ShaderPass::ShadowVolumeSweep:
      s = "shadow-volume-sweep-pass";
      break;
    case ShaderPass::ShadowVolumeGather:
      s = "shadow-volume-gather-pass";
      break;
    case ShaderPass::MeshCamera:
      s = "mesh-camera-pass";
      break;
    case ShaderPass::MeshLight:
      s = "mesh-light-pass";
      break;
  }

  // Passes whose source depends on the technique (its lookup, the sweep's opaque variant).
  if (v.pass == ShaderPass::Raycast || v.pass == ShaderPass::ShadowVolume ||
      v.pass == ShaderPass::ShadowVolumeSweep || v.pass == ShaderPass::ShadowVolumeGather)
    s += "." + techniqueName(v.technique);
  if (v.trace) s += ".trace";
  if (const char* f = faultDefine(v.fault)) s += std::string(".") + f;
  return s;
}

std::vector<ProgramVariant> allVariants() {
  std::vector<ProgramVariant> out;
  for (const std::string& name : knownTechniques()) {
    Technique tech = parseTechniqueName(name);
    out.push_back({ShaderPass::Raycast, tech, false, ShaderFault::None});
    out.push_back({ShaderPass::Raycast, tech, true, ShaderFault::None});
    if (isCached(tech)) out.push_back({ShaderPass::ShadowVolume, tech, false, ShaderFault::None});
    if (tech == Technique::RaysCached || tech == Technique::RaysOpaqueCached) {
      out.push_back({ShaderPass::ShadowVolumeSweep, tech, false, ShaderFault::None});
      out.push_back({ShaderPass::ShadowVolumeGather, tech, false, ShaderFault::None});
    }
  }
  out.push_back({ShaderPass::ShadowMap, Technique::ShadowMap, false, ShaderFault::None});
  out.push_back({ShaderPass::DeepShadowMap, Technique::DeepShadowMap, false, ShaderFault::None});
  out.push_back({ShaderPass::MeshCamera, Technique::None, false, ShaderFault::None});
  out.push_back({ShaderPass::MeshLight, Technique::None, false, ShaderFault::None});
  out.push_back({ShaderPass::Raycast, Technique::Rays, true, ShaderFault::NoOpacityCorrection});
  out.push_back(
      {ShaderPass::Raycast, Technique::DeepShadowMap, true, ShaderFault::DeepShadowLayerOffByOne});
  out.push_back({ShaderPass::Raycast, Technique::ShadowMap, true, ShaderFault::PcfShifted});
  out.push_back({ShaderPass::Raycast, Technique::None, true, ShaderFault::PixelLocalError});
  return out;
}

std::string rewriteShaderLog(const std::string& log) {
  static const std::regex ref(R"((^|[\s(])(\d+):(\d+)(\(\d+\))?)");
  std::string out;
  auto begin = std::sregex_iterator(log.begin(), log.end(), ref);
  size_t last = 0;
  const auto& files = shaderFiles();
  for (auto it = begin; it != std::sregex_iterator(); ++it) {
    const std::smatch& m = *it;
    out.append(log, last, size_t(m.position(0)) - last);
    int n = std::stoi(m[2].str());
    std::string file = n == 0 ? "<preamble>"
                       : n <= int(files.size())
                           ? "shaders/" + std::string(files[size_t(n - 1)].name)
                           : "<source " + m[2].str() + ">";
    out += m[1].str() + file + ":" + m[3].str() + m[4].str();
    last = size_t(m.position(0) + m.length(0));
  }
  out.append(log, last, std::string::npos);
  return out;
}

}  // namespace vs::gpu
