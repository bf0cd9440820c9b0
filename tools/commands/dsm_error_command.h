// `volshadow dsm-error`: the deep shadow map's own error over a grid of settings (see
// reference/analysis/dsm_error.h for what is measured, README "The deep shadow map's own error").
#pragma once

#include <string>
#include <vector>

struct DsmErrorFlags {
  std::vector<std::string> sets, vary;
  std::string outDir;  // empty: print only
  int kMax = 8, floorStride = 0, threads = 0;
  bool asJson = false, plots = true;
};

// Exit code per tools/cli/exit_codes.h; throws vs::InputError on bad input before writing anything.
int cmdDsmError(const std::string& scene, const DsmErrorFlags& flags);
