// @brief The GL 4.5 core entry points the GPU path calls, as one X-macro table loaded through
// the context's getProcAddress (OSMesaGetProcAddress or eglGetProcAddress), so no code links
// against libGL's symbols and the EGL backend works against libEGL + libOpenGL.
#pragma once

#include <GL/glcorearb.h>

#include <string>

#include "gl_native.h"

namespace vs::gpu {

// X(name without the gl prefix, pointer type)
#define VS_GL_FUNCTIONS(X)                                     \
  X(GetString, PFNGLGETSTRINGPROC)                             \
  X(GetIntegerv, PFNGLGETINTEGERVPROC)                         \
  X(GetError, PFNGLGETERRORPROC)                               \
  X(IsTexture, PFNGLISTEXTUREPROC)                             \
  X(IsBuffer, PFNGLISBUFFERPROC)                               \
  X(IsProgram, PFNGLISPROGRAMPROC)                             \
  X(IsFramebuffer, PFNGLISFRAMEBUFFERPROC)                     \
  X(Enable, PFNGLENABLEPROC)                                   \
  X(Disable, PFNGLDISABLEPROC)                                 \
  X(CullFace, PFNGLCULLFACEPROC)                               \
  X(Viewport, PFNGLVIEWPORTPROC)                               \
  X(Scissor, PFNGLSCISSORPROC)                                 \
  X(ClearBufferfv, PFNGLCLEARBUFFERFVPROC)                     \
  X(DrawArrays, PFNGLDRAWARRAYSPROC)                           \
  X(GenVertexArrays, PFNGLGENVERTEXARRAYSPROC)                 \
  X(BindVertexArray, PFNGLBINDVERTEXARRAYPROC)                 \
  X(DeleteVertexArrays, PFNGLDELETEVERTEXARRAYSPROC)           \
  X(CreateShader, PFNGLCREATESHADERPROC)                       \
  X(ShaderSource, PFNGLSHADERSOURCEPROC)                       \
  X(CompileShader, PFNGLCOMPILESHADERPROC)                     \
  X(GetShaderiv, PFNGLGETSHADERIVPROC)                         \
  X(GetShaderInfoLog, PFNGLGETSHADERINFOLOGPROC)               \
  X(DeleteShader, PFNGLDELETESHADERPROC)                       \
  X(CreateProgram, PFNGLCREATEPROGRAMPROC)                     \
  X(AttachShader, PFNGLATTACHSHADERPROC)                       \
  X(LinkProgram, PFNGLLINKPROGRAMPROC)                         \
  X(GetProgramiv, PFNGLGETPROGRAMIVPROC)                       \
  X(GetProgramInfoLog, PFNGLGETPROGRAMINFOLOGPROC)             \
  X(DeleteProgram, PFNGLDELETEPROGRAMPROC)                     \
  X(UseProgram, PFNGLUSEPROGRAMPROC)                           \
  X(GetProgramResourceIndex, PFNGLGETPROGRAMRESOURCEINDEXPROC) \
  X(GetProgramResourceiv, PFNGLGETPROGRAMRESOURCEIVPROC)       \
  X(GetUniformIndices, PFNGLGETUNIFORMINDICESPROC)             \
  X(GetActiveUniformsiv, PFNGLGETACTIVEUNIFORMSIVPROC)         \
  X(UniformBlockBinding, PFNGLUNIFORMBLOCKBINDINGPROC)         \
  X(GenBuffers, PFNGLGENBUFFERSPROC)                           \
  X(BindBuffer, PFNGLBINDBUFFERPROC)                           \
  X(BufferData, PFNGLBUFFERDATAPROC)                           \
  X(BindBufferBase, PFNGLBINDBUFFERBASEPROC)                   \
  X(DeleteBuffers, PFNGLDELETEBUFFERSPROC)                     \
  X(GetBufferSubData, PFNGLGETBUFFERSUBDATAPROC)               \
  X(GenTextures, PFNGLGENTEXTURESPROC)                         \
  X(BindTexture, PFNGLBINDTEXTUREPROC)                         \
  X(TexImage1D, PFNGLTEXIMAGE1DPROC)                           \
  X(TexImage2D, PFNGLTEXIMAGE2DPROC)                           \
  X(TexImage3D, PFNGLTEXIMAGE3DPROC)                           \
  X(TexParameteri, PFNGLTEXPARAMETERIPROC)                     \
  X(ActiveTexture, PFNGLACTIVETEXTUREPROC)                     \
  X(DeleteTextures, PFNGLDELETETEXTURESPROC)                   \
  X(PixelStorei, PFNGLPIXELSTOREIPROC)                         \
  X(GenFramebuffers, PFNGLGENFRAMEBUFFERSPROC)                 \
  X(BindFramebuffer, PFNGLBINDFRAMEBUFFERPROC)                 \
  X(FramebufferTexture2D, PFNGLFRAMEBUFFERTEXTURE2DPROC)       \
  X(FramebufferTextureLayer, PFNGLFRAMEBUFFERTEXTURELAYERPROC) \
  X(CheckFramebufferStatus, PFNGLCHECKFRAMEBUFFERSTATUSPROC)   \
  X(DrawBuffers, PFNGLDRAWBUFFERSPROC)                         \
  X(ReadBuffer, PFNGLREADBUFFERPROC)                           \
  X(ReadPixels, PFNGLREADPIXELSPROC)                           \
  X(GetTexImage, PFNGLGETTEXIMAGEPROC)                         \
  X(DeleteFramebuffers, PFNGLDELETEFRAMEBUFFERSPROC)           \
  X(Finish, PFNGLFINISHPROC)                                   \
  X(DispatchCompute, PFNGLDISPATCHCOMPUTEPROC)                 \
  X(MemoryBarrier, PFNGLMEMORYBARRIERPROC)                     \
  X(Uniform4i, PFNGLUNIFORM4IPROC)                             \
  X(Uniform4f, PFNGLUNIFORM4FPROC)                             \
  X(BindImageTexture, PFNGLBINDIMAGETEXTUREPROC)               \
  X(DebugMessageCallback, PFNGLDEBUGMESSAGECALLBACKPROC)       \
  X(DebugMessageControl, PFNGLDEBUGMESSAGECONTROLPROC)

struct GlApi {
#define VS_GL_DECLARE(name, type) type name = nullptr;
  VS_GL_FUNCTIONS(VS_GL_DECLARE)
#undef VS_GL_DECLARE
};

// Loads every entry of the table; throws GpuError naming the first one the driver lacks.
GlApi loadGlApi(GetProcFn getProc);

}  // namespace vs::gpu
