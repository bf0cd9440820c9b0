// @brief Compiles and links one program variant; a compile error names shaders/<file>.glsl and
// the line, and linking checks the `Frame` block against FrameBlock (size and every member's
// offset), so a C++/GLSL layout mismatch is an error rather than wrong pixels.
#pragma once

#include "gl_context.h"
#include "shader_sources.h"

namespace vs::gpu {

class GlProgram {
 public:
  GlProgram(const GlContext& ctx, const ProgramVariant& variant);
  ~GlProgram();
  GlProgram(const GlProgram&) = delete;
  GlProgram& operator=(const GlProgram&) = delete;
  GLuint id() const { return id_; }

 private:
  const GlContext& ctx_;
  GLuint id_ = 0;
};

}  // namespace vs::gpu
