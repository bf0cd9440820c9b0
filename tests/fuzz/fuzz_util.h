// @brief Shared plumbing of the parser fuzz targets: a private scratch folder, the split of one
// fuzz input into the files a parser reads, and the rule for what counts as a finding.
//
// The parsers take paths (they read headers, then data files beside them), so each input is
// written to files in a folder of this process and parsed from there: the library's own code
// path, file reads included. Bad input must end in vs::InputError; any other exception escapes
// LLVMFuzzerTestOneInput, aborts, and libFuzzer keeps the input as a crash.
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace vs::fuzz {

// Separates the files packed into one input: a line no valid header or scene contains.
constexpr std::string_view kPartSeparator = "\n=====\n";

// A folder of this process, on tmpfs where there is one (the targets write every input), removed
// at exit.
inline const std::filesystem::path& scratchDir() {
  // Never destroyed: the exit handler that removes the folder runs after static destructors.
  static const std::filesystem::path* const dir = [] {
    namespace fs = std::filesystem;
    const fs::path base =
        fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    auto* d = new fs::path(base / ("volshadow-fuzz-" + std::to_string(getpid())));
    fs::create_directories(*d);
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(scratchDir(), ec);
    });
    return d;
  }();
  return *dir;
}

// The input split at each kPartSeparator; a missing part is empty.
inline std::vector<std::string> splitParts(const uint8_t* data, size_t size, size_t parts) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> out;
  while (out.size() + 1 < parts) {
    const size_t at = text.find(kPartSeparator);
    if (at == std::string_view::npos) break;
    out.emplace_back(text.substr(0, at));
    text.remove_prefix(at + kPartSeparator.size());
  }
  out.emplace_back(text);
  out.resize(parts);
  return out;
}

// Writes `bytes` to scratchDir()/name, replacing what was there.
inline std::string writeScratch(const std::string& name, std::string_view bytes) {
  const std::filesystem::path p = scratchDir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out) std::abort();  // the harness itself failed, not the parser
  return p.string();
}

// Removes every file the previous input left, so no input sees another's files.
inline void clearScratch() {
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(scratchDir(), ec))
    std::filesystem::remove_all(e.path(), ec);
}

}  // namespace vs::fuzz
