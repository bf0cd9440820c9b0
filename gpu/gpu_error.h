// @brief The exception of the GPU path: no context, a shader that does not compile, a GL error.
// The command-line tool reports it as "GPU path failed" with its own exit code.
#pragma once

#include <stdexcept>
#include <string>

namespace vs::gpu {

class GpuError : public std::runtime_error {
 public:
  explicit GpuError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace vs::gpu
