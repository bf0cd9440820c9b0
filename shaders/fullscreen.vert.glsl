// @brief One triangle covering the viewport: the light-space passes run one fragment per map
// texel, at its centre. Its corners (-3, -3), (7, -3), (-3, 7) leave two clip-space units of
// margin on every side of the viewport (the long edge is x + y = 4), so no rounding of the
// rasterizer's edges (nor a position or w off by a fraction) can drop a border texel; clipping
// removes the rest at no cost.
const float kCorner = -3.0, kSpan = 10.0;

void main() {
  vec2 p = vec2(kCorner + kSpan * float(gl_VertexID & 1), kCorner + kSpan * float(gl_VertexID >> 1));
  gl_Position = vec4(p, 0.0, 1.0);
}
