// @brief The contact sheet's geometry and its composition from tiles: two rows of equal square
// cells (frames above, error heat maps below), each with a two-line label strip under it, and a
// title strip on top. Text is drawn by OpenImageIO's render_text with a DejaVu font.
#pragma once

#include <string>
#include <vector>

#include "frame/renderer.h"

namespace vs::sheet {

// The Debian fonts-dejavu-core font the labels are drawn with.
constexpr const char* kFontPath = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";
constexpr int kRows = 2;        // frames, then heat maps
constexpr int kLabelLines = 2;  // name, figures

struct SheetLayout {
  int columns = 0, cell = 0;
  int pad = 0, fontSize = 0, lineHeight = 0;
  int labelHeight() const { return kLabelLines * lineHeight; }
  int titleHeight() const { return lineHeight + pad; }
  int width() const { return pad + columns * (cell + pad); }
  int height() const { return titleHeight() + kRows * (cell + labelHeight() + pad) + pad; }
  int cellX(int column) const { return pad + column * (cell + pad); }
  int cellY(int row) const { return titleHeight() + pad + row * (cell + labelHeight() + pad); }
  int labelY(int row) const { return cellY(row) + cell; }
};

// The layout of `columns` cells of `cell` pixels a side; throws std::invalid_argument for
// fewer than one column or a cell under kMinCell.
constexpr int kMinCell = 8;
SheetLayout makeLayout(int columns, int cell);

struct Tile {
  Image image;  // R, G, B (and A, premultiplied) of any size: drawn scaled to the cell
  std::string name, figures;  // the label's two lines (either may be empty)
};

struct SheetContent {
  std::string title;
  std::vector<Tile> frames, heatMaps;  // one per column each, same count
};

// The sheet's background (linear grey): what a tile's alpha lets through and the label strips'.
constexpr float kBackground = 0.02f;

// Draws the sheet: R, G, B, A (A = 1). Throws InputError naming kFontPath when the font is
// missing, std::invalid_argument when the rows' counts differ.
Image composeSheet(const SheetContent& content, int cell);

}  // namespace vs::sheet
