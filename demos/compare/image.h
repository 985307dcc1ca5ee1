#pragma once
/// An 8-bit RGB image with the few drawing calls the plots and frame labels need (lines,
/// rectangles, a built-in 5x7 bitmap font), written as PNG with libpng.

#include <array>
#include <cstdint>
#include <filesystem>
#include <string_view>
#include <vector>

namespace chimera::compare {

using Rgb = std::array<std::uint8_t, 3>;

/// Row-major, top row first, 3 bytes per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;

  Image() = default;
  /// A width x height image filled with `fill` (sizes >= 1).
  Image(int w, int h, Rgb fill = {255, 255, 255});

  /// Sets a pixel; outside the image: nothing.
  void set(int x, int y, Rgb c);
  Rgb get(int x, int y) const;
  /// Filled rectangle [x0, x1) x [y0, y1), clipped.
  void fillRect(int x0, int y0, int x1, int y1, Rgb c);
  /// Line of `thickness` pixels between two points (sub-pixel ends), clipped.
  void line(double x0, double y0, double x1, double y1, Rgb c, int thickness = 1);
  /// Draws `text` with its top-left corner at (x, y); each font pixel is scale x scale pixels.
  /// Unknown characters are drawn as a box. Returns the width drawn.
  int text(int x, int y, std::string_view text, Rgb c, int scale = 1);
  /// Copies `src` with its top-left corner at (x, y), clipped.
  void blit(const Image& src, int x, int y);
};

/// Width in pixels of `text` at `scale`.
int textWidth(std::string_view text, int scale = 1);
/// Height in pixels of one line of text at `scale`.
inline int textHeight(int scale = 1) {
  return 7 * scale;
}

/// Writes the image as an 8-bit RGB PNG. Throws chimera::Error naming the file on failure.
void writePng(const Image& image, const std::filesystem::path& file);
/// Reads an 8-bit RGB or RGBA PNG (for tests). Throws chimera::Error on failure.
Image readPng(const std::filesystem::path& file);

}  // namespace chimera::compare
