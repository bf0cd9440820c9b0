// @brief A frame's statistics as the JSON of `render --json` and `demo --json` ("stats").
#pragma once

#include <nlohmann/json.hpp>

#include "frame/prepared_scene.h"
#include "frame/renderer.h"

namespace vs::cli {

nlohmann::json renderStatsJson(const PreparedScene& prepared, const RenderStats& stats);

}  // namespace vs::cli
