// @brief Writes an output under a temporary name beside its target and renames it into place,
// so a failed or interrupted write never leaves a half-written or clobbered file.
#pragma once

#include <filesystem>
#include <string>

namespace vs {

class AtomicFile {
 public:
  // Checks that the target's directory exists and is writable; throws InputError otherwise.
  explicit AtomicFile(std::string targetPath);
  ~AtomicFile();  // removes the temporary file unless commit() succeeded
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  // The temporary path to write; it keeps the target's extension so format-by-extension works.
  const std::string& tempPath() const { return temp_; }
  const std::string& targetPath() const { return target_; }
  // Renames the temporary file over the target; throws InputError on failure.
  void commit();

 private:
  std::string target_, temp_;
  bool committed_ = false;
};

// Throws InputError(path, field) if a file could not be created at `path`'s directory.
void checkWritable(const std::string& path, const std::string& field);

}  // namespace vs
