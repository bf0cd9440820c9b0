#include "cli/render_stats_json.h"

namespace vs::cli {

nlohmann::json renderStatsJson(const PreparedScene& p, const RenderStats& st) {
  return {{"rays", st.rays},
          {"samples_evaluated", st.samplesEvaluated},
          {"samples_skipped", st.samplesSkipped},
          {"samples_shaded", st.samplesShaded},
          {"samples_per_second", st.samplesPerSecond()},
          {"sample_positions_per_second", st.positionsPerSecond()},
          {"mesh_hits", st.meshHits},
          {"meshes", p.scene.meshes.size()},
          {"mesh_triangles", p.meshes ? p.meshes->triangleCount() : 0},
          {"empty_blocks", p.skip.emptyCount()},
          {"blocks", p.skip.empty.size()},
          {"shadow_volume_cells", st.shadowCellsAll},
          {"shadow_volume_cells_built", st.shadowCellsBuilt},
          {"shadow_volume_cells_readable", st.shadowCellsReadable},
          {"threads", st.threads}};
}

}  // namespace vs::cli
