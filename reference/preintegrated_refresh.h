// @brief Keeping a reused prepared scene's pre-integrated table in step with its scene.
#pragma once

#include "renderer.h"

namespace vs {

// A prepared scene reused with another render.step (the sweep swaps the scene of one prepared
// volume) needs its pre-integrated table rebuilt for the new segment length; the 1D table does
// not depend on the step. Does nothing when the table already fits.
inline void refreshPreintegratedTable(PreparedScene& p) {
  const double ratio = p.scene.render.stepVoxels / p.scene.render.referenceStepVoxels;
  if (!p.scene.transfer.preintegrated) {
    p.preint = PreintegratedTable{};
    return;
  }
  if (p.preint.valid() && p.preint.stepRatio == ratio) return;
  p.preint = buildPreintegratedTable(p.table.entries, ratio);
}

}  // namespace vs
