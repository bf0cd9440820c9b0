// A copy of the project's shaders with one planted difference, for tests that need the GPU's
// images to differ from the CPU's: since both run the reference's own exp2/log2/pow, the two
// agree to the bit on the built-ins, so no tolerance can be shown failing on noise alone.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace vs::test {

// `dir`/planted-shaders, for `parity --shader-dir`: the compositing weight 0.1% heavier.
inline std::string plantedShaderDir(const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path out = fs::path(dir) / "planted-shaders";
  fs::remove_all(out);
  fs::copy(fs::path(VOLSHADOW_SOURCE_DIR) / "shaders", out);
  std::ifstream in(out / "common.glsl");
  std::stringstream text;
  text << in.rdbuf();
  std::string s = text.str();
  const std::string from = "float w = (1.0 - dst.a) * alpha;";
  const size_t at = s.find(from);
  EXPECT_NE(at, std::string::npos) << "common.glsl's compositing weight moved";
  if (at != std::string::npos)
    s.replace(at, from.size(), "float w = (1.0 - dst.a) * alpha * 1.001;");
  std::ofstream(out / "common.glsl") << s;
  return out.string();
}

}  // namespace vs::test
