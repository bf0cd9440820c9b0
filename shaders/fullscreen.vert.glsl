// @brief One triangle covering the viewport: the light-space passes run one fragment per map
// texel, at its centre.
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID >> 1) * 4 - 1));
  gl_Position = vec4(p, 0.0, 1.0);
}
