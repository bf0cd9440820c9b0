#include "sheet_layout.h"

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "base/error.h"

namespace vs::sheet {
namespace {

// Label type from a tenth of the cell, kept legible on small cells and modest on large ones.
constexpr int kCellsPerFont = 10;
constexpr int kMinFont = 7, kMaxFont = 14;
constexpr int kLineLeading = 3;  // pixels between lines
constexpr int kMinPad = 2, kCellsPerPad = 32;
constexpr float kTextGrey = 0.85f;  // linear: light grey on the dark background

void requireFont() {
  if (!std::filesystem::exists(kFontPath))
    throw InputError(kFontPath, "font",
                     "the label font is missing (install the Debian package fonts-dejavu-core)");
}

// The tile scaled to the cell by nearest neighbour (a frame's pixels stay sharp: the heat maps
// are read pixel by pixel) and composited over the background.
void pasteTile(OIIO::ImageBuf& buf, const Image& img, int x0, int y0, int cell) {
  if (img.width <= 0 || img.height <= 0) return;
  const int a = img.channelIndex("A");
  for (int y = 0; y < cell; ++y)
    for (int x = 0; x < cell; ++x) {
      const int sx = x * img.width / cell, sy = y * img.height / cell;
      const float alpha = a >= 0 ? img.at(sx, sy, a) : 1.0f;
      float px[4] = {0, 0, 0, 1};
      for (int c = 0; c < 3; ++c) px[c] = img.at(sx, sy, c) + (1.0f - alpha) * kBackground;
      buf.setpixel(x0 + x, y0 + y, px, 4);
    }
}

// Largest font size up to the layout's at which `text` fits `width` pixels.
int fittingFont(const std::string& text, int fontSize, int width) {
  for (int f = fontSize; f > kMinFont; --f)
    if (OIIO::ImageBufAlgo::text_size(text, f, kFontPath).width() <= width) return f;
  return kMinFont;
}

void drawLine(OIIO::ImageBuf& buf, const std::string& text, int x, int y, int width, int font) {
  if (text.empty()) return;
  const float colour[4] = {kTextGrey, kTextGrey, kTextGrey, 1.0f};
  // Clipped to its own box: a label too long even at the smallest type never runs into the next.
  const OIIO::ROI box(x, x + width, 0, buf.spec().height, 0, 1, 0, buf.nchannels());
  if (!OIIO::ImageBufAlgo::render_text(buf, x, y, text, fittingFont(text, font, width), kFontPath,
                                       colour, OIIO::ImageBufAlgo::TextAlignX::Left,
                                       OIIO::ImageBufAlgo::TextAlignY::Top, 0, box))
    throw InputError(kFontPath, "font", "render_text failed: " + buf.geterror());
}

void drawTile(OIIO::ImageBuf& buf, const SheetLayout& l, const Tile& t, int row, int column) {
  pasteTile(buf, t.image, l.cellX(column), l.cellY(row), l.cell);
  const int y = l.labelY(row) + 1;
  drawLine(buf, t.name, l.cellX(column), y, l.cell, l.fontSize);
  drawLine(buf, t.figures, l.cellX(column), y + l.lineHeight, l.cell, l.fontSize);
}

}  // namespace

SheetLayout makeLayout(int columns, int cell) {
  if (columns < 1 || cell < kMinCell)
    throw std::invalid_argument("sheet layout: at least one column of cells of 8 pixels or more");
  SheetLayout l;
  l.columns = columns;
  l.cell = cell;
  l.pad = std::max(kMinPad, cell / kCellsPerPad);
  l.fontSize = std::clamp(cell / kCellsPerFont, kMinFont, kMaxFont);
  l.lineHeight = l.fontSize + kLineLeading;
  return l;
}

Image composeSheet(const SheetContent& content, int cell) {
  if (content.frames.size() != content.heatMaps.size())
    throw std::invalid_argument("composeSheet: as many heat maps as frames");
  requireFont();
  const SheetLayout l = makeLayout(int(content.frames.size()), cell);
  OIIO::ImageBuf buf(OIIO::ImageSpec(l.width(), l.height(), 4, OIIO::TypeDesc::FLOAT));
  const float bg[4] = {kBackground, kBackground, kBackground, 1.0f};
  OIIO::ImageBufAlgo::fill(buf, bg);
  for (int c = 0; c < l.columns; ++c) {
    drawTile(buf, l, content.frames[size_t(c)], 0, c);
    drawTile(buf, l, content.heatMaps[size_t(c)], 1, c);
  }
  drawLine(buf, content.title, l.pad, l.pad / 2, l.width() - 2 * l.pad, l.fontSize);
  Image out;
  out.width = l.width();
  out.height = l.height();
  out.channels = {"R", "G", "B", "A"};
  out.pixels.resize(size_t(out.width) * size_t(out.height) * 4);
  buf.get_pixels(OIIO::ROI(0, out.width, 0, out.height, 0, 1, 0, 4), OIIO::TypeDesc::FLOAT,
                 out.pixels.data());
  return out;
}

}  // namespace vs::sheet
