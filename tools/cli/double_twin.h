// @brief The double-precision twin of the reference (volshadow_double, the same sources built
// with VOLSHADOW_DOUBLE) run as a subprocess on one frame, its image read back: the float
// build's rounding error is the difference of the two images.
#pragma once

#include <string>
#include <vector>

#include "frame/renderer.h"

namespace vs {

// volshadow_double beside the running executable (the build puts both in tools/).
std::string defaultDoubleBinary();

// Throws InputError naming --double-binary unless `binary` is an executable file.
void requireDoubleBinary(const std::string& binary);

// Renders `scene` with the overrides `sets` ("key=value") in `mode` by the twin at `binary`,
// into a fresh temporary directory that is removed afterwards. Throws InputError naming
// --double-binary when `binary` is not an executable file, std::runtime_error when the twin
// fails (its exit status in the message).
Image renderDoubleTwin(const std::string& binary, const std::string& scene,
                       const std::vector<std::string>& sets, ShadowMode mode, int threads);

}  // namespace vs
