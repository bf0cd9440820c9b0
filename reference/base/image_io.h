// @brief Image output through OpenImageIO: EXR keeps every float channel by name; PNG is the
// 8-bit sRGB-encoded RGBA for viewing. Written to a temporary name and renamed into place.
#pragma once

#include <string>

#include "base/atomic_file.h"
#include "base/image.h"

namespace vs {

// Throws InputError naming the path when the extension is neither .exr nor .png or the write
// fails; the target is then left as it was.
void writeImage(const std::string& path, const Image& image);
// Writes `image` to `file`'s temporary path (its target's extension decides the format); the
// caller commits it, alone or with an OutputBatch. Throws InputError naming the target.
void writeImage(AtomicFile& file, const Image& image);
// Reads an EXR or PNG back (tests, comparisons). Throws InputError.
Image readImage(const std::string& path);
// True for the extensions writeImage accepts.
bool isSupportedImagePath(const std::string& path);

}  // namespace vs
