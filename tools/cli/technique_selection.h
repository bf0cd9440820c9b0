// @brief The per-technique runs of the GPU commands (parity, bench-gpu): the techniques that
// --technique names, and each run's scene overrides.
#pragma once

#include <string>
#include <vector>

#include "scene/scene.h"

namespace vs::cli {

// `flag` is a technique name or "all" (every technique, in the table's order); InputError
// naming --technique otherwise.
std::vector<std::string> techniquesOf(const std::string& flag);

// The --set values for a run of `technique`: the parity tolerances (`parity.*`) left out, a
// technique parameter kept only for the techniques that take it, `technique.name` last.
std::vector<Override> overridesFor(const std::vector<std::string>& sets,
                                   const std::string& technique);

}  // namespace vs::cli
