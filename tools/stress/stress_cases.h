// @brief The stress suite's cases: small scenes built in memory, each with its volume, the
// closed form it is held to (if any) and the mild neighbour its cost is compared with.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "stress.h"

namespace vs::stress {

// Closed-form checks of one run: (prepared scene, frame, mode, perturbation of expectations).
using ClosedForm =
    std::function<std::vector<Check>(const PreparedScene&, const Image&, ShadowMode, double)>;

struct Case {
  std::string name, group;
  nlohmann::json scene;       // a scene document; "technique" holds parameters, not the name
  RawGrid grid;               // the volume, in memory
  bool quick = false;         // in the quick subset
  std::string mild;           // the mild neighbour whose cost this case is held to ("": none)
  double costScale = 1;       // the cost the case is expected to have relative to `mild`
  bool expectVisible = true;  // some pixel must have non-zero opacity
  // An InputError containing this text is the documented answer for techniques with maps
  // (a point light inside their sphere); empty: any error fails.
  std::string mapsReject;
  ClosedForm closedForm;
};

std::vector<Case> buildCases();

// Builds the scene of `c` for one technique (parameters the technique does not take dropped).
Scene caseScene(const Case& c, const std::string& technique);

// Volumes the cases and studies share.
RawGrid constantGrid(ivec3 dims, float value);
RawGrid smoothBallGrid(int n);  // a Gaussian blob, smooth at every scale the steps probe

}  // namespace vs::stress
