// Helpers shared by the test suites: in-memory volumes, small scenes, image comparison that
// writes the image, the reference and their difference to a folder when they do not match.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <random>
#include <string>

#include "base/image_io.h"
#include "frame/renderer.h"
#include "scene/scene.h"

namespace vs::test {

inline std::string outputDir(const std::string& name) {
  std::filesystem::path p = std::filesystem::path(VOLSHADOW_TEST_OUTPUT_DIR) / name;
  std::filesystem::create_directories(p);
  return p.string();
}

// Runs the volshadow tool with `args`; the exit code and stdout + stderr together.
struct CliRun {
  int exitCode;
  std::string output;
};
// Runs a shell command line; its exit code and stdout + stderr together.
inline CliRun runCommand(const std::string& commandLine) {
  std::string cmd = commandLine + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}
// `env` is prefixed to the command line ("NAME=value ").
inline CliRun runCli(const std::string& args, const std::string& env = "") {
  return runCommand(env + std::string(VOLSHADOW_CLI) + " " + args);
}

inline RawGrid makeGrid(ivec3 dims, const std::function<float(int, int, int)>& f) {
  RawGrid g;
  g.dims = dims;
  g.type = VoxelType::Float32;
  g.values.resize(size_t(dims.x) * dims.y * dims.z);
  for (int z = 0; z < dims.z; ++z)
    for (int y = 0; y < dims.y; ++y)
      for (int x = 0; x < dims.x; ++x)
        g.values[size_t(x) + size_t(dims.x) * (size_t(y) + size_t(dims.y) * z)] = f(x, y, z);
  return g;
}

// A scene that looks head-on down -z at the volume with an orthographic camera narrower than
// the volume (every ray crosses the full depth), unshaded, no early termination, clear
// background, and a transfer function of constant colour white and alpha `alpha`.
inline Scene headOnScene(double alpha, int pixels = 8) {
  Scene s;
  s.transfer.keys = {{0.0, {1, 1, 1, alpha}}, {1.0, {1, 1, 1, alpha}}};
  s.camera.type = "orthographic";
  s.camera.position = glm::dvec3(0, 0, 1000);
  s.camera.orthoWidth = 4.0;
  s.shading.enabled = false;
  s.render.width = s.render.height = pixels;
  s.render.stepVoxels = 1.0;
  s.render.terminationOpacity = 1.0;
  s.render.background = glm::dvec4(0.0);
  s.volume.window = glm::dvec2(0.0, 1.0);
  return s;
}

inline Image renderPrepared(const PreparedScene& p, ShadowMode mode = ShadowMode::Discrete,
                            int threads = 0, RenderStats* statsOut = nullptr) {
  RenderOptions opt;
  opt.mode = mode;
  opt.threads = threads;
  RenderStats st;
  Image img = renderFrame(p, opt, st);
  if (statsOut) *statsOut = st;
  return img;
}

inline Image render(const Scene& scene, const RawGrid& grid, int threads = 0,
                    RenderStats* statsOut = nullptr) {
  return renderPrepared(prepareScene(scene, grid), ShadowMode::Discrete, threads, statsOut);
}

// Bitwise comparison; on mismatch writes <dir>/<name>_{image,reference,difference}.exr.
inline ::testing::AssertionResult imagesIdentical(const Image& image, const Image& reference,
                                                  const std::string& name) {
  if (image.width == reference.width && image.height == reference.height &&
      image.channels == reference.channels &&
      std::memcmp(image.pixels.data(), reference.pixels.data(),
                  image.pixels.size() * sizeof(float)) == 0)
    return ::testing::AssertionSuccess();
  std::string dir = outputDir("mismatch");
  size_t differing = 0;
  if (image.pixels.size() == reference.pixels.size()) {
    Image diff = image;
    for (size_t i = 0; i < diff.pixels.size(); ++i) {
      diff.pixels[i] = std::abs(image.pixels[i] - reference.pixels[i]);
      if (image.pixels[i] != reference.pixels[i]) ++differing;
    }
    writeImage(dir + "/" + name + "_difference.exr", diff);
  }
  writeImage(dir + "/" + name + "_image.exr", image);
  writeImage(dir + "/" + name + "_reference.exr", reference);
  return ::testing::AssertionFailure()
         << name << ": " << differing << " values differ; images written to " << dir;
}

// A random texture of random dims (1 .. 12 per axis, so 1-texel axes clamp the whole footprint)
// storing a random window of itself, as a cropped volume stores its content.
struct RandomTexture {
  std::vector<float> window;
  VolumeTexture tex;
  RandomTexture(std::mt19937& rng, bool cropped) {
    std::uniform_int_distribution<int> dim(1, 12);
    const ivec3 dims(dim(rng), dim(rng), dim(rng));
    ivec3 lo(0), size = dims;
    if (cropped) {
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::uniform_int_distribution<int>(0, dims[a] - 1)(rng);
        size[a] = std::uniform_int_distribution<int>(1, dims[a] - lo[a])(rng);
      }
    }
    std::uniform_real_distribution<float> value(0.0f, 1.0f);
    window.resize(size_t(size.x) * size.y * size.z);
    for (float& v : window) v = value(rng);
    tex = makeVolumeTexture(window.data(), dims, lo, size);
  }
};

}  // namespace vs::test
