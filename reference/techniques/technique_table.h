// @brief The one table of shadow techniques: a row per technique (its scene name, the keys it
// takes, the data it keeps, its per-point lookup, its exact form, how parity compares it).
// Every switch over techniques reads this table or switches exhaustively over one of its
// columns (-Werror=switch: no `default:`), so adding a technique is its own files plus a row.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>

// A switch over these enums that misses a case (and has no `default:`) is an error in every
// file that includes this table.
#pragma GCC diagnostic error "-Wswitch"

namespace vs {

// The techniques, in the table's order (the enum, the rows and the GLSL defines follow it).
#define VS_TECHNIQUES(X) \
  X(None)                \
  X(RaysOpaque)          \
  X(Rays)                \
  X(RaysOpaqueCached)    \
  X(RaysCached)          \
  X(ShadowMap)           \
  X(DeepShadowMap)       \
  X(DeepShadowMapCached)

enum class Technique {
#define VS_TECHNIQUE_ENUMERATOR(id) id,
  VS_TECHNIQUES(VS_TECHNIQUE_ENUMERATOR)
#undef VS_TECHNIQUE_ENUMERATOR
};

#define VS_TECHNIQUE_PLUS_ONE(id) +1
inline constexpr std::size_t kTechniqueCount = 0 VS_TECHNIQUES(VS_TECHNIQUE_PLUS_ONE);
#undef VS_TECHNIQUE_PLUS_ONE

// The light-space map a technique builds before a frame (meshes add their depth map to any
// technique whose lookup is not One).
enum class MapData { None, ShadowMap, DeepShadowMap };

// A technique's shadow factor at a point, uncached form (what a shadow-volume cell stores):
// withShadowFunction / uncachedShadow on the CPU, uncachedShadow in shaders/shadow_volume.glsl.
enum class ShadowLookup {
  One,                  // S = 1
  FeelerOpaque,         // feeler ray, S = 0 at the first sample >= tau
  FeelerTransmittance,  // feeler ray, S = prod(1 - a_k)
  ShadowMap,            // depth test against the shadow map, PCF
  DeepShadowMap         // the deep shadow map's polyline at the light distance
};

// The continuous quantity a technique approximates: no shadow, the opaque 0/1 test of the
// light path against tau, or the light path's transmittance (exact modes, the sweep).
enum class ExactForm { None, Opaque, Transmittance };

// How parity compares the technique's S between the CPU and GPU images.
enum class ParityShadow {
  Constant,        // S = 1: nothing to compare
  ThresholdCount,  // a count of 0/1 tests per sample (k / pcf^2): any difference is an event
  ThresholdCells,  // 0/1 shadow-volume cells blended: a differing cell is an event
  Transmittance    // a product along the light path: within the envelope, per light sample
};

struct TechniqueInfo {
  Technique technique;
  std::string_view name;  // `technique.name`
  std::string_view keys;  // the scene keys it takes beside `name`, space-separated
  MapData map;            // the light-space map it builds
  bool cached;            // keeps a shadow volume of its lookup (the paper's PP)
  ShadowLookup lookup;    // its factor at a point (uncached)
  ExactForm exact;        // what its exact modes integrate
  ParityShadow parity;    // how parity compares its S
};
// The GPU passes follow from the row: the map pass of `map`, the shadow-volume pass when
// `cached`, the raycast variant of the technique (gpu/gpu_renderer.cpp, render_plan.cpp).

inline constexpr std::array<TechniqueInfo, kTechniqueCount> kTechniques = {{
    {Technique::None, "none", "", MapData::None, false, ShadowLookup::One, ExactForm::None,
     ParityShadow::Constant},
    {Technique::RaysOpaque, "rays-opaque", "tau feeler_step offset resolution", MapData::None,
     false, ShadowLookup::FeelerOpaque, ExactForm::Opaque, ParityShadow::ThresholdCount},
    {Technique::Rays, "rays", "feeler_step offset resolution shadow_cutoff", MapData::None, false,
     ShadowLookup::FeelerTransmittance, ExactForm::Transmittance, ParityShadow::Transmittance},
    {Technique::RaysOpaqueCached, "rays-opaque-cached",
     "tau feeler_step offset resolution shadow_volume_resolution build", MapData::None, true,
     ShadowLookup::FeelerOpaque, ExactForm::Opaque, ParityShadow::ThresholdCells},
    {Technique::RaysCached, "rays-cached",
     "feeler_step offset resolution shadow_volume_resolution build shadow_cutoff", MapData::None,
     true, ShadowLookup::FeelerTransmittance, ExactForm::Transmittance,
     ParityShadow::Transmittance},
    {Technique::ShadowMap, "shadow-map", "tau feeler_step bias pcf resolution", MapData::ShadowMap,
     false, ShadowLookup::ShadowMap, ExactForm::Opaque, ParityShadow::ThresholdCount},
    {Technique::DeepShadowMap, "deep-shadow-map",
     "tau feeler_step bias epsilon layers max_segment_samples resolution compression",
     MapData::DeepShadowMap, false, ShadowLookup::DeepShadowMap, ExactForm::Transmittance,
     ParityShadow::Transmittance},
    {Technique::DeepShadowMapCached, "deep-shadow-map-cached",
     "tau feeler_step bias epsilon layers max_segment_samples resolution "
     "shadow_volume_resolution compression",
     MapData::DeepShadowMap, true, ShadowLookup::DeepShadowMap, ExactForm::Transmittance,
     ParityShadow::Transmittance},
}};

constexpr const TechniqueInfo& techniqueInfo(Technique t) { return kTechniques[std::size_t(t)]; }
// The row named `name` (a `technique.name`), null when none is.
constexpr const TechniqueInfo* findTechnique(std::string_view name) {
  for (const TechniqueInfo& row : kTechniques)
    if (row.name == name) return &row;
  return nullptr;
}

namespace technique_table_detail {
// Row i describes enumerator i, and no row is left empty (a missing row is value-initialised).
constexpr bool rowsFollowTheEnum() {
  for (std::size_t i = 0; i < kTechniques.size(); ++i)
    if (std::size_t(kTechniques[i].technique) != i || kTechniques[i].name.empty()) return false;
  return true;
}
// A map lookup needs its map; a cached technique caches a lookup that is not One.
constexpr bool lookupsHaveTheirData() {
  for (const TechniqueInfo& r : kTechniques) {
    if ((r.lookup == ShadowLookup::ShadowMap) != (r.map == MapData::ShadowMap)) return false;
    if ((r.lookup == ShadowLookup::DeepShadowMap) != (r.map == MapData::DeepShadowMap))
      return false;
    if (r.cached && r.lookup == ShadowLookup::One) return false;
  }
  return true;
}
}  // namespace technique_table_detail
static_assert(technique_table_detail::rowsFollowTheEnum(),
              "kTechniques needs one row per VS_TECHNIQUES entry, in its order");
static_assert(technique_table_detail::lookupsHaveTheirData(),
              "a technique's lookup and the map it keeps disagree");

constexpr bool isCached(Technique t) { return techniqueInfo(t).cached; }  // a shadow volume
constexpr bool usesMap(Technique t) {  // a shadow map or deep shadow map
  return techniqueInfo(t).map != MapData::None;
}
constexpr ExactForm exactFormOf(Technique t) { return techniqueInfo(t).exact; }
// The exact shadow factor is 0/1 and jumps (the opaque techniques).
constexpr bool hasStepShadow(Technique t) { return exactFormOf(t) == ExactForm::Opaque; }

}  // namespace vs
