#include "base/image_io.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "base/atomic_file.h"
#include "base/error.h"

namespace vs {
namespace {

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& c : ext) c = char(std::tolower(c));
  return ext;
}

// The sRGB transfer curve (IEC 61966-2-1).
float linearToSrgb(float v) {
  v = std::clamp(v, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

}  // namespace

bool isSupportedImagePath(const std::string& path) {
  std::string ext = lowerExtension(path);
  return ext == ".exr" || ext == ".png";
}

void writeImage(const std::string& path, const Image& image) {
  if (!isSupportedImagePath(path))
    throw InputError(path, "output", "unsupported image extension (use .exr or .png)");
  AtomicFile file(path);
  writeImage(file, image);
  file.commit();
}

void writeImage(AtomicFile& file, const Image& image) {
  const std::string& path = file.targetPath();
  if (!isSupportedImagePath(path))
    throw InputError(path, "output", "unsupported image extension (use .exr or .png)");
  auto out = OIIO::ImageOutput::create(file.tempPath());
  if (!out) throw InputError(path, "output", "cannot create an image writer: " + OIIO::geterror());
  const bool png = lowerExtension(path) == ".png";
  bool ok = false;
  if (png) {
    // Unpremultiply for PNG's straight alpha, then encode.
    OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
    std::vector<uint8_t> bytes(size_t(image.width) * image.height * 4);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        float a = image.at(x, y, 3);
        uint8_t* px = &bytes[(size_t(y) * image.width + x) * 4];
        for (int c = 0; c < 3; ++c) {
          float v = a > 0 ? image.at(x, y, c) / a : 0.0f;
          px[c] = uint8_t(std::lround(linearToSrgb(v) * 255.0f));
        }
        px[3] = uint8_t(std::lround(std::clamp(a, 0.0f, 1.0f) * 255.0f));
      }
    ok = out->open(file.tempPath(), spec) &&
         out->write_image(OIIO::TypeDesc::UINT8, bytes.data()) && out->close();
  } else {
    OIIO::ImageSpec spec(image.width, image.height, int(image.channels.size()),
                         OIIO::TypeDesc::FLOAT);
    spec.channelnames = image.channels;
    spec.alpha_channel = image.channelIndex("A");
    spec.attribute("compression", "zip");
    ok = out->open(file.tempPath(), spec) &&
         out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data()) && out->close();
  }
  if (!ok) throw InputError(path, "output", "write failed: " + out->geterror());
}

Image readImage(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw InputError(path, "", "cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Image img;
  img.width = spec.width;
  img.height = spec.height;
  img.channels = spec.channelnames;
  img.pixels.resize(size_t(spec.width) * spec.height * spec.nchannels);
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, img.pixels.data()))
    throw InputError(path, "", "cannot read image: " + in->geterror());
  return img;
}

}  // namespace vs
