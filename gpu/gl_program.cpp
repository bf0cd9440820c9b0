#include "gl_program.h"

#include <vector>

#include "gpu_error.h"
#include "shader_interface.h"

namespace vs::gpu {
namespace {

GLenum glStage(ShaderStage s) {
  switch (s) {
    case ShaderStage::Vertex:
      return GL_VERTEX_SHADER;
    case ShaderStage::Fragment:
      return GL_FRAGMENT_SHADER;
    case ShaderStage::Compute:
      return GL_COMPUTE_SHADER;
  }
  return GL_FRAGMENT_SHADER;
}

const char* stageName(ShaderStage s) {
  switch (s) {
    case ShaderStage::Vertex:
      return "vertex";
    case ShaderStage::Fragment:
      return "fragment";
    case ShaderStage::Compute:
      return "compute";
  }
  return "";
}

// A shader's or program's info log, with source numbers turned into file names.
template <class GetIv, class GetLog>
std::string infoLog(GLuint object, GetIv getIv, GetLog getLog) {
  GLint len = 0;
  getIv(object, GL_INFO_LOG_LENGTH, &len);
  std::string log(size_t(std::max(len, 1)), '\0');
  getLog(object, len, nullptr, log.data());
  return rewriteShaderLog(log.c_str());
}

// The GL-reported layout of `Frame` against FrameBlock's; throws naming the first difference.
void checkFrameBlock(const GlApi& gl, GLuint program, const std::string& name) {
  GLuint block = gl.GetProgramResourceIndex(program, GL_UNIFORM_BLOCK, "Frame");
  if (block == GL_INVALID_INDEX) return;  // a pass that reads no uniform
  GLenum prop = GL_BUFFER_DATA_SIZE;
  GLint size = 0;
  gl.GetProgramResourceiv(program, GL_UNIFORM_BLOCK, block, 1, &prop, 1, nullptr, &size);
  if (size != GLint(sizeof(FrameBlock)))
    throw GpuError(name + ": uniform block Frame is " + std::to_string(size) + " bytes in GLSL, " +
                   std::to_string(sizeof(FrameBlock)) + " in C++ (gpu/shader_interface.h)");
  struct Member {
    const char* name;
    size_t offset;
  };
  const Member members[] = {
#define VS_MEMBER(ctype, gltype, m) {#m, offsetof(FrameBlock, m)},
      VS_FRAME_BLOCK(VS_MEMBER)
#undef VS_MEMBER
  };
  for (const Member& m : members) {
    GLuint index = GL_INVALID_INDEX;
    gl.GetUniformIndices(program, 1, &m.name, &index);
    if (index == GL_INVALID_INDEX)
      throw GpuError(name + ": uniform block member Frame." + m.name + " is missing in GLSL");
    GLint offset = -1;
    gl.GetActiveUniformsiv(program, 1, &index, GL_UNIFORM_OFFSET, &offset);
    if (offset != GLint(m.offset))
      throw GpuError(name + ": Frame." + m.name + " is at offset " + std::to_string(offset) +
                     " in GLSL, " + std::to_string(m.offset) + " in C++ (gpu/shader_interface.h)");
  }
}

}  // namespace

GlProgram::GlProgram(const GlContext& ctx, const ProgramVariant& variant) : ctx_(ctx) {
  const GlApi& gl = ctx.gl();
  const std::string name = variantName(variant);
  std::vector<GLuint> shaders;
  auto cleanup = [&] {
    for (GLuint s : shaders) gl.DeleteShader(s);
  };
  id_ = gl.CreateProgram();
  for (ShaderStage stage : passStages(variant.pass)) {
    std::string src = assembleStage(variant, stage);
    GLuint sh = gl.CreateShader(glStage(stage));
    shaders.push_back(sh);
    const char* text = src.c_str();
    gl.ShaderSource(sh, 1, &text, nullptr);
    gl.CompileShader(sh);
    GLint ok = 0;
    gl.GetShaderiv(sh, GL_COMPILE_STATUS, &ok);
    if (!ok) {
      std::string log = infoLog(sh, gl.GetShaderiv, gl.GetShaderInfoLog);
      cleanup();
      gl.DeleteProgram(id_);
      throw GpuError(name + ": " + stageName(stage) + " shader does not compile:\n" + log);
    }
    gl.AttachShader(id_, sh);
  }
  gl.LinkProgram(id_);
  cleanup();
  GLint ok = 0;
  gl.GetProgramiv(id_, GL_LINK_STATUS, &ok);
  if (!ok) {
    std::string log = infoLog(id_, gl.GetProgramiv, gl.GetProgramInfoLog);
    gl.DeleteProgram(id_);
    throw GpuError(name + ": program does not link:\n" + log);
  }
  try {
    checkFrameBlock(gl, id_, name);
  } catch (...) {
    gl.DeleteProgram(id_);
    throw;
  }
  ctx.check("linking " + name);
}

GlProgram::~GlProgram() { ctx_.gl().DeleteProgram(id_); }

}  // namespace vs::gpu
