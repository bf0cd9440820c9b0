// @brief Writes an output under a temporary name beside its target and renames it into place,
// so a failed or interrupted write never leaves a half-written or clobbered file.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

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

// Several outputs committed together: each is written under its temporary name, and none is
// renamed into place until commit(), after every write has succeeded; a batch destroyed
// without commit() removes its temporaries and leaves every target as it was. (The renames
// themselves are not one atomic step: after all writes succeeded, a rename that still fails is
// reported, and the targets renamed before it keep their new contents.)
class OutputBatch {
 public:
  // Checks the target (as AtomicFile does) and that no earlier entry has the same path;
  // throws InputError naming `field` otherwise.
  AtomicFile& add(const std::string& targetPath, const std::string& field = "output");
  void commit();
  size_t size() const { return files_.size(); }

 private:
  std::vector<std::unique_ptr<AtomicFile>> files_;
};

// Throws InputError(path, field) if a file could not be created at `path`'s directory.
void checkWritable(const std::string& path, const std::string& field);

}  // namespace vs
