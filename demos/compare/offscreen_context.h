#pragma once
/// An offscreen OpenGL 3.3 core context through Mesa's OSMesa (llvmpipe): no display needed.
/// It renders at twice the requested size and read() averages 2 x 2 pixels (anti-aliasing).

#include "image.h"

#include <memory>

namespace chimera::compare {

class OffscreenContext {
 public:
  /// Creates and makes current a context whose read() images are width x height. Throws
  /// chimera::Error when OSMesa cannot create a 3.3 core context.
  OffscreenContext(int width, int height);
  ~OffscreenContext();
  OffscreenContext(const OffscreenContext&) = delete;
  OffscreenContext& operator=(const OffscreenContext&) = delete;

  /// Framebuffer size in pixels (twice the image size).
  int pixelWidth() const { return 2 * width_; }
  int pixelHeight() const { return 2 * height_; }
  /// Finishes rendering and returns the framebuffer, downsampled, top row first.
  Image read() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int width_, height_;
};

}  // namespace chimera::compare
