// @brief The output folder of a command's --out: created with its parents before the work.
#pragma once

#include <string>

namespace vs::cli {

// Creates `dir` and its parents if missing; InputError naming --out when it cannot.
void createOutputDir(const std::string& dir);

}  // namespace vs::cli
