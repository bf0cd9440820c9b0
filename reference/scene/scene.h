// @brief The scene model: volume source, transfer function, camera, light, shading, render
// settings, meshes and technique. Parsed from JSON (or a built-in name) with every value
// checked, every default documented here, and `--set key=value` overrides applied first.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "kernels/real.h"
#include "volume/transfer_function.h"
#include "volume/volume.h"

namespace vs {

class InputError;

struct VolumeDesc {
  VolumeSource source;
  std::optional<glm::dvec3> spacing;  // default: from the file, else 1 (world units per voxel)
  std::optional<glm::dvec2> window;   // default: defaultWindow() of the data
};

struct CameraDesc {
  std::string type = "perspective";  // perspective | orthographic
  double fovDeg = 30.0;              // vertical field of view, degrees (perspective)
  std::optional<double> orthoWidth;  // world units (orthographic); default: fits the volume
  // Explicit placement, used when `position` is given ...
  std::optional<glm::dvec3> position;  // world space
  glm::dvec3 lookAt{0.0};              // world space; the volume centre is the origin
  glm::dvec3 up{0.0, 1.0, 0.0};
  // ... otherwise an orbit around the volume centre.
  double azimuthDeg = 30.0;        // about +y, 0 looks along -z
  double elevationDeg = 20.0;      // above the xz plane
  std::optional<double> distance;  // world units; default: the bounding sphere fills the view
};

struct LightDesc {
  std::string type = "directional";  // directional | point
  glm::dvec3 direction{0.5, 0.8,
                       0.6};  // directional: from the scene towards the light (normalized)
  glm::dvec3 position{0.0, 200.0, 200.0};  // point: world space
  glm::dvec3 color{1.0};
  double intensity = 1.0;
};

// Henyey-Greenstein g is limited to [-0.999, 0.999]: the phase function's peak grows as
// 2 / (4 pi (1 - |g|)^2), and at |g| -> 1 float's 1 - g loses every bit (a 0 base, inf).
constexpr double kMaxAnisotropy = 0.999;

struct ShadingDesc {
  bool enabled = true;  // off: a sample's colour is its transfer-function colour
  // phong, emission-absorption or single-scattering (common.h: shadeSample).
  std::string model = "phong";
  double ambient = 0.25, diffuse = 0.75, specular = 0.35, shininess = 32.0;
  double anisotropy = 0.0;  // single-scattering: Henyey-Greenstein g; 0 is isotropic
};

// Range of render.exact_error: below 1e-12 double rounding of the integrals (about 1e-15 per
// operation over millions of them) approaches it; above 0.1 it is no reference.
constexpr double kMinExactError = 1e-12, kMaxExactError = 0.1;

struct RenderDesc {
  int width = 512, height = 512;
  double stepVoxels = 0.5;           // primary-ray step, in units of the smallest voxel spacing
  double referenceStepVoxels = 1.0;  // step the transfer function's alpha is defined for
  double terminationOpacity = 0.99;  // early ray termination; 1 turns it off
  // Exact modes: requested absolute error on S and on each colour channel.
  double exactError = 1e-5;
  glm::dvec4 background{0.0, 0.0, 0.0, 1.0};  // premultiplied-over background, RGBA
  bool emptySpaceSkipping = true;             // skip blocks whose transfer-function alpha is 0
  // The render plan leaves out work that cannot change a pixel; false runs every stage the
  // scene names, the debug switch the identity tests compare against.
  bool leaveOut = true;
  int tileSize = 16;  // pixels per tile side for the thread scheduler
  // The CPU's primary march in SIMD lanes (reference/simd/simd_march.h) where it can take the
  // scene; false runs the scalar march, the readable reference it is bitwise identical to.
  bool simd = true;
};

struct MeshDesc {
  std::string file;     // .obj or .ply
  std::string builtin;  // plane | box | torus
  glm::dvec3 color{0.8};
  glm::dvec3 translate{0.0};  // world units
  glm::dvec3 rotateDeg{0.0};  // Euler angles about x, then y, then z
  glm::dvec3 scale{1.0};
};

// The shadow technique and its parameters (`technique.*`). Each technique accepts only the keys
// it uses; distances are in voxels (of the smallest spacing).
struct TechniqueDesc {
  std::string name = "none";
  double tau = 0.5;               // `tau`: shadow threshold on intensity (opaque tests, first hit)
  double feelerStepVoxels = 0.5;  // `feeler_step`: feeler and map-ray step
  double offsetVoxels = 2.0;      // `offset`: from a sample to its first feeler sample
  double biasVoxels = 2.0;        // `bias`: shadow-map / deep-shadow-map lookup depth bias
  int pcf = 1;                    // `pcf`: PCF kernel side k (1: hard shadow)
  // `resolution`: shadow / deep shadow map side, texels; for the feeler techniques, the side of
  // the meshes' light-space depth map (used only when the scene has meshes).
  int mapResolution = 512;
  double epsilon = 0.01;        // `epsilon`: deep shadow map error value
  int layers = 8;               // `layers`: deep shadow map layers
  int maxSegmentSamples = 255;  // `max_segment_samples`: longest deep shadow map segment
  // `compression`: how a deep shadow map texel is compressed (deep_shadow_compression.h):
  // greedy (the paper's), avsm, opacity-slices or uncompressed.
  std::string compression = "greedy";
  std::optional<glm::ivec3> shadowVolumeResolution;  // `shadow_volume_resolution`: default dims
  // `build`: how rays-cached / rays-opaque-cached fill their shadow volume: "feelers" (one
  // feeler per cell, the paper's) or "sweep" (light-sweep propagation, shadow_volume_sweep.h).
  std::string build = "feelers";
  // `shadow_cutoff`: a transmittance feeler (rays, the feeler build of rays-cached) stops once
  // its transmittance is at or below this, S the transmittance there (vdb_render's shadow-ray
  // `-cutoff`): S overestimates the whole path's product by at most the cutoff. 0: it never
  // stops early (the opaque floor only).
  double shadowCutoff = 0;
};

struct Scene {
  std::string sourceName;  // file path or builtin:<name>, for messages
  VolumeDesc volume;
  TransferFunction transfer;
  CameraDesc camera;
  LightDesc light;
  ShadingDesc shading;
  RenderDesc render;
  std::vector<MeshDesc> meshes;
  TechniqueDesc technique;
};

// One `--set key=value` override. The value is read as JSON when it parses as JSON, as a list
// of numbers when it is comma-separated numbers ("0.5,0.8,0.3"), else as a string.
struct Override {
  std::string key, value;
};
Override parseOverride(const std::string& text);  // "render.width=256"

// Loads a scene file or `builtin:<name>`, applies the overrides in order, and validates.
// Throws InputError naming the file and the dotted field.
Scene loadScene(const std::string& nameOrPath, const std::vector<Override>& overrides = {});
// Parses an already-read JSON document (`sourceName` names it in errors).
Scene parseScene(const nlohmann::json& doc, const std::string& sourceName);
// Parses JSON strictly: a duplicate key at any depth, or a number beyond a double's range, is
// an InputError naming `file` and the dotted field (under `prefix`); malformed text says so.
nlohmann::json parseJsonStrict(const std::string& text, const std::string& file,
                               const std::string& prefix = "");
// True for parseJsonStrict's error on text that is not JSON at all (a caller may then read the
// text as something else, as `--set` reads a string).
bool isMalformedJson(const InputError& e);
// Reads a JSON file with parseJsonStrict. A missing, unreadable file or a directory is an
// InputError naming it.
nlohmann::json readJsonFile(const std::string& path);
// The scene with every default filled in, as `volshadow info` prints it.
nlohmann::json sceneToJson(const Scene& scene);

// Techniques this build renders (`technique.name`).
const std::vector<std::string>& knownTechniques();
// Whether technique `name` takes the parameter `key` (as in `technique.<key>`).
bool techniqueTakes(const std::string& name, const std::string& key);

}  // namespace vs
