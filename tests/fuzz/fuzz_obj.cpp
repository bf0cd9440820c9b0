// Fuzz target: Wavefront OBJ meshes through loadMeshes (assimp). Input: the file m.obj.
#include "fuzz_mesh_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  vs::fuzz::fuzzMeshFile(data, size, "m.obj");
  return 0;
}
