#include "cli/bench_scene.h"

namespace vs::cli {

std::vector<std::string> benchSets(const std::vector<std::string>& sets) {
  std::vector<std::string> out = {"render.width=512", "render.height=512", "render.step=0.5"};
  out.insert(out.end(), sets.begin(), sets.end());
  return out;
}

}  // namespace vs::cli
