#include "cli/output_dir.h"

#include <filesystem>
#include <system_error>

#include "base/error.h"

namespace vs::cli {

void createOutputDir(const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir, "--out", "cannot create directory: " + ec.message());
}

}  // namespace vs::cli
