#include "cli/technique_selection.h"

#include <algorithm>

#include "base/error.h"

namespace vs::cli {
namespace {
constexpr size_t kTechniquePrefix = sizeof("technique.") - 1;
}

std::vector<std::string> techniquesOf(const std::string& flag) {
  if (flag == "all") return knownTechniques();
  const auto& known = knownTechniques();
  if (std::find(known.begin(), known.end(), flag) == known.end()) {
    std::string list;
    for (const auto& n : known) list += ", " + n;
    throw InputError("<command line>", "--technique",
                     "unknown technique '" + flag + "' (all" + list + ")");
  }
  return {flag};
}

std::vector<Override> overridesFor(const std::vector<std::string>& sets,
                                   const std::string& technique) {
  std::vector<Override> out;
  for (const auto& s : sets) {
    Override o = parseOverride(s);
    if (o.key.starts_with("parity.")) continue;  // tolerances, not scene values
    if (o.key.starts_with("technique.") && o.key != "technique.name" &&
        !techniqueTakes(technique, o.key.substr(kTechniquePrefix)))
      continue;
    out.push_back(o);
  }
  out.push_back({"technique.name", technique});
  return out;
}

}  // namespace vs::cli
