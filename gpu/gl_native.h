// @brief The platform side of a GL context, declared without GL headers: the backends' own
// headers (osmesa.h pulls in GL/gl.h) do not mix with glcorearb.h, so each backend lives in a
// translation unit of its own and hands over only its entry-point lookup.
#pragma once

#include <memory>

namespace vs::gpu {

enum class GlBackend { OSMesa, Egl };

using GetProcFn = void* (*)(const char* name);

// A context made current on this thread; destroyed with the object.
class NativeContext {
 public:
  virtual ~NativeContext() = default;
  virtual GetProcFn getProc() const = 0;
  // Makes the context current on this thread again (another context may have been made
  // current since); throws GpuError when it cannot.
  virtual void makeCurrent() = 0;
};
std::unique_ptr<NativeContext> createOSMesaNative();  // gl_context_osmesa.cpp
std::unique_ptr<NativeContext> createEglNative();     // gl_context_egl.cpp

}  // namespace vs::gpu
