#include "cli/command.h"

#include <cstdio>
#include <exception>

#include "base/error.h"
#include "cli/exit_codes.h"
#include "gpu_error.h"

namespace vs::cli {

int runCommand(const Command& command) {
  try {
    return command.run();
  } catch (const gpu::GpuError& e) {
    std::fprintf(stderr, "volshadow: error: GPU path failed: %s\n", e.what());
    return exit_code::kGpuFailed;
  } catch (const InputError& e) {
    const std::string file = command.errorScene ? command.errorScene() : "<input>";
    std::fprintf(stderr, "volshadow: error: %s\n", withFile(e, file).what());
    return exit_code::kBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "volshadow: internal error: %s\n", e.what());
    return exit_code::kInternal;
  }
}

}  // namespace vs::cli
