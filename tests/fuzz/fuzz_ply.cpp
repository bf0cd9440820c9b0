// Fuzz target: PLY meshes through loadMeshes (volshadow's PLY pre-check, then assimp). Input:
// the file m.ply.
#include "fuzz_mesh_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vs::fuzz::fuzzMeshFile(data, size, "m.ply");
  return 0;
}
