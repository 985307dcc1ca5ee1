#pragma once
/// Draws a DrawList (draw_list.h, built once per frame from a SceneWorld) with OpenGL 3.3 core
/// into the current framebuffer: rigid bodies as shaded meshes of their shapes (boxes, spheres,
/// capsules, cylinders, cones; hull fragments as the spheres of their points), live clusters as
/// their skinned meshes and/or particle spheres (RenderOptions), ropes as spheres, static
/// geometry, and the region of interest as a translucent sphere. Needs a current 3.3 core context
/// (OSMesa for the headless runner); the viewer can use the same class with its own window context.

#include "draw_list.h"

#include <memory>

namespace chimera::compare {

class Renderer {
 public:
  /// Compiles the shaders and uploads the meshes into the current context. Throws
  /// chimera::Error on a shader compile or link failure.
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Clears the viewport (x, y, width, height; pixels, origin bottom left) and draws the list
  /// into it from `camera` (null: the list's camera). Reads nothing but the list.
  void draw(const DrawList& list, int width, int height, const scenes::CameraDesc* camera = nullptr,
            int x = 0, int y = 0);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chimera::compare
