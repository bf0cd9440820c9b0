// @brief The volume's bounding box as 12 triangles, wound counter-clockwise seen from outside,
// so culling front faces leaves the back faces: their fragments are the pixels the raycaster
// runs for (see raycaster.glsl). Corner c is (c & 1, c >> 1 & 1, c >> 2 & 1) of the box.
const int kBoxCorners[36] = int[36](0, 4, 6, 0, 6, 2,   // -x
                                    1, 3, 7, 1, 7, 5,   // +x
                                    0, 1, 5, 0, 5, 4,   // -y
                                    2, 6, 7, 2, 7, 3,   // +y
                                    0, 2, 3, 0, 3, 1,   // -z
                                    4, 5, 7, 4, 7, 6);  // +z
void main() {
  if (meshParams.x != 0) {
    // With meshes every pixel runs: vertices 0-2 cover the viewport, the rest are degenerate.
    int v = min(gl_VertexID, 2);
    gl_Position = vec4(float((v & 1) * 4 - 1), float((v >> 1) * 4 - 1), 0.0, 1.0);
    return;
  }
  int c = kBoxCorners[gl_VertexID];
  vec3 corner = vec3(float(c & 1), float((c >> 1) & 1), float((c >> 2) & 1));
  vec3 pWorld = boxMinWorld.xyz + corner * (boxMaxWorld.xyz - boxMinWorld.xyz);
  gl_Position = clipFromWorld * vec4(pWorld, 1.0);
}
