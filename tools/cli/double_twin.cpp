#include "cli/double_twin.h"

#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "base/error.h"
#include "base/image_io.h"

extern char** environ;

namespace vs {
namespace {

namespace fs = std::filesystem;

// A temporary directory, removed with what is in it when this goes out of scope.
class TempDir {
 public:
  TempDir() {
    // mkdtemp replaces the trailing six X with a unique name and creates the folder.
    std::string pattern = (fs::temp_directory_path() / "volshadow-twin-XXXXXX").string();
    if (!::mkdtemp(pattern.data()))
      throw std::runtime_error("cannot create a temporary directory under " +
                               fs::temp_directory_path().string());
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// Runs argv[0] with argv (no shell: arguments pass as they are); returns its exit status.
int runAndWait(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (::posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start " + args[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw std::runtime_error("waiting for " + args[0] + " failed");
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

std::string defaultDoubleBinary() {
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("volshadow_double") : (self.parent_path() / "volshadow_double").string();
}

void requireDoubleBinary(const std::string& binary) {
  if (!fs::is_regular_file(binary) || ::access(binary.c_str(), X_OK) != 0)
    throw InputError(binary, "--double-binary",
                     "not an executable file (build the volshadow_double target)");
}

Image renderDoubleTwin(const std::string& binary, const std::string& scene,
                       const std::vector<std::string>& sets, ShadowMode mode, int threads) {
  requireDoubleBinary(binary);
  TempDir dir;
  const std::string out = (dir.path() / "double.exr").string();
  std::vector<std::string> args = {binary,      scene,
                                   "--output",  out,
                                   "--mode",    shadowModeName(mode),
                                   "--threads", std::to_string(threads)};
  for (const std::string& s : sets) args.insert(args.end(), {"--set", s});
  const int status = runAndWait(args);
  if (status != 0)
    throw std::runtime_error(binary + " failed with exit status " + std::to_string(status));
  return readImage(out);
}

}  // namespace vs
