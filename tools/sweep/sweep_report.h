// @brief The merge step: every point's record into sweep.json, sweep.csv (a row per point),
// pareto.png (matplotlib, tools/sweep/plot_pareto.py) and report.md (the table and image strips
// of the front), committed together so a failed merge leaves no partial report.
#pragma once

#include <nlohmann/json.hpp>

#include "sweep_plan.h"

namespace vs::sweep {

// The front is over (colour RMSE, ms per frame with the data rebuilt every frame), among the
// shadow techniques (`none` has no shadow model to be measured against).
constexpr const char* kParetoError = "colour_rmse";
constexpr const char* kParetoTime = "ms_total";

// Reads every point (throws InputError naming a missing one), marks the front, writes the
// outputs; returns sweep.json's content.
nlohmann::json mergeSweep(const Plan& plan);

// The CSV of the rows (exposed for the tests).
std::string sweepCsv(const nlohmann::json& rows);

}  // namespace vs::sweep
