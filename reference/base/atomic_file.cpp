#include "base/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <system_error>

#include "base/error.h"

namespace vs {
namespace fs = std::filesystem;

void checkWritable(const std::string& path, const std::string& field) {
  if (path.empty()) throw InputError("<command line>", field, "output path is empty");
  fs::path p(path);
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError(path, field, "directory '" + dir.string() + "' does not exist");
  if (fs::is_directory(p, ec)) throw InputError(path, field, "is a directory");
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(path, field, "directory '" + dir.string() + "' is not writable");
}

AtomicFile::AtomicFile(std::string targetPath) : target_(std::move(targetPath)) {
  checkWritable(target_, "output");
  static std::atomic<unsigned> counter{0};
  fs::path p(target_);
  std::string stem = p.stem().string(), ext = p.extension().string();
  fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
  temp_ = (dir / ("." + stem + ".tmp" + std::to_string(::getpid()) + "-" +
                  std::to_string(counter++) + ext))
              .string();
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_, ec);
  }
}

void AtomicFile::commit() {
  std::error_code ec;
  fs::rename(temp_, target_, ec);
  if (ec) throw InputError(target_, "output", "cannot rename temporary file: " + ec.message());
  committed_ = true;
}

AtomicFile& OutputBatch::add(const std::string& targetPath, const std::string& field) {
  checkWritable(targetPath, field);
  const fs::path target = fs::absolute(targetPath).lexically_normal();
  for (const auto& f : files_)
    if (fs::absolute(f->targetPath()).lexically_normal() == target)
      throw InputError(targetPath, field, "is given twice as an output");
  files_.push_back(std::make_unique<AtomicFile>(targetPath));
  return *files_.back();
}

void OutputBatch::commit() {
  for (auto& f : files_) f->commit();
}

}  // namespace vs
