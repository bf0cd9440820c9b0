// @brief A scene made ready to render: its volume loaded, windowed and cropped, its transfer
// and pre-integrated tables, its empty-space grid and its meshes' BVH; and the uniform values
// (RaycastSetup) a frame of it reads.
#pragma once

#include <memory>
#include <optional>

#include "march/raycaster.h"
#include "scene/scene.h"
#include "volume/preintegrated_table.h"
#include "volume/volume_crop.h"

namespace vs {

struct MeshScene;  // mesh/mesh_scene.h

struct PreparedScene {
  Scene scene;
  Volume volume;
  VolumeCrop crop;          // what was cropped (reference/volume/volume_crop.h)
  glm::dvec2 window{0, 1};  // the window applied (resolved default if the scene gave none)
  TransferTable table;
  PreintegratedTable preint;  // empty unless transfer_function.preintegrated
  EmptySpaceGrid skip;        // empty when render.empty_space_skipping is off
  // The meshes' Embree scene; null (and no Embree device) when the scene lists no meshes.
  std::shared_ptr<const MeshScene> meshes;
  double loadMs = 0;       // reading or generating the volume
  double buildMs = 0;      // window, transfer table, empty-space grid
  double meshBuildMs = 0;  // reading the meshes and building their BVH
};

// How far prepareScene crops (render.leave_out true): to the cells the scene's transfer
// function and tau can see (reference/volume/volume_crop.h, cropToSeen), or only to the content,
// for a prepared volume that callers render with other techniques, tau or classification (the
// sweep and the contact sheet swap the scene of one prepared volume).
enum class CropTo { Seen, Content };

// Loads the volume (file or built-in), applies spacing and window, crops it when
// render.leave_out is true (a VDB to its content before it is densified), builds the tables.
PreparedScene prepareScene(const Scene& scene, CropTo cropTo = CropTo::Seen);
// The same with the volume's data given (tests, callers that generate data in memory).
PreparedScene prepareScene(const Scene& scene, RawGrid grid, CropTo cropTo = CropTo::Seen);
// The intensity threshold the scene's technique tests (`technique.tau`), if it tests one.
std::optional<double> tauTestedBy(const Scene& scene);

// A prepared scene reused with another render.step (the sweep swaps the scene of one prepared
// volume) needs its pre-integrated table rebuilt for the new segment length; the 1D table does
// not depend on the step. Does nothing when the table already fits.
void refreshPreintegratedTable(PreparedScene& prepared);

// The uniform values of one frame.
RaycastSetup makeRaycastSetup(const PreparedScene& prepared);

}  // namespace vs
