// OSMesa renders into memory we own; its buffer is bottom row first, RGBA.
#include "offscreen_context.h"

#include <chimera/pbd/error.h>

#define GL_GLEXT_PROTOTYPES
#include <GL/osmesa.h>

#include <string>
#include <vector>

namespace chimera::compare {

struct OffscreenContext::Impl {
  OSMesaContext context = nullptr;
  std::vector<unsigned char> buffer;
};

OffscreenContext::OffscreenContext(int width, int height)
    : impl_(std::make_unique<Impl>()), width_(width), height_(height) {
  const int attribs[] = {OSMESA_FORMAT,
                         OSMESA_RGBA,
                         OSMESA_DEPTH_BITS,
                         24,
                         OSMESA_PROFILE,
                         OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION,
                         3,
                         OSMESA_CONTEXT_MINOR_VERSION,
                         3,
                         0};
  impl_->context = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!impl_->context) throw Error("OSMesa: cannot create an OpenGL 3.3 core context");
  impl_->buffer.resize(std::size_t(pixelWidth()) * pixelHeight() * 4);
  if (!OSMesaMakeCurrent(impl_->context, impl_->buffer.data(), GL_UNSIGNED_BYTE, pixelWidth(),
                         pixelHeight())) {
    OSMesaDestroyContext(impl_->context);
    throw Error("OSMesa: cannot make the context current (" + std::to_string(pixelWidth()) + " x " +
                std::to_string(pixelHeight()) + ")");
  }
}

OffscreenContext::~OffscreenContext() {
  if (impl_ && impl_->context) OSMesaDestroyContext(impl_->context);
}

Image OffscreenContext::read() const {
  glFinish();
  Image out(width_, height_);
  const int pw = pixelWidth(), ph = pixelHeight();
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      Rgb c{};
      for (int k = 0; k < 3; ++k) {
        int sum = 0;
        for (int dy = 0; dy < 2; ++dy)
          for (int dx = 0; dx < 2; ++dx) {
            const int sy = ph - 1 - (2 * y + dy);  // bottom row first
            sum += impl_->buffer[(std::size_t(sy) * pw + 2 * x + dx) * 4 + k];
          }
        c[k] = std::uint8_t((sum + 2) / 4);
      }
      out.set(x, y, c);
    }
  return out;
}

}  // namespace chimera::compare
