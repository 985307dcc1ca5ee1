#pragma once
/// Draws a SceneWorld with OpenGL 3.3 core into the current framebuffer: rigid bodies as shaded
/// meshes of their shapes (boxes, spheres, capsules, cylinders, cones; hull fragments as the
/// spheres of their points), live clusters as their shape's mesh skinned to their particles
/// and/or as particle spheres (RenderOptions), ropes as spheres, static geometry, and the
/// region of interest as a translucent sphere. Needs a current 3.3 core context (OSMesa for the
/// headless runner); the viewer can use the same class with its own window context.

#include "scene_world.h"

#include <memory>

namespace chimera::compare {

/// How bodies in the Particles representation are drawn.
struct RenderOptions {
  /// As their shape's render mesh deformed by skinning to the particles (body shapes without a
  /// mesh, convex hulls, fall back to spheres).
  bool clusterMeshes = true;
  /// As their particles' spheres; with clusterMeshes too, the mesh is drawn translucent over
  /// them. Both false: spheres.
  bool clusterParticles = false;
};

class Renderer {
 public:
  /// Compiles the shaders and uploads the meshes into the current context. Throws
  /// chimera::Error on a shader compile or link failure.
  Renderer();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Clears the viewport (x, y, width, height; pixels, origin bottom left) and draws the world
  /// into it from `camera` (null: the scene's camera).
  void draw(const scenes::SceneWorld& world, int width, int height,
            const scenes::CameraDesc* camera = nullptr, int x = 0, int y = 0);

  RenderOptions& options();
  const RenderOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace chimera::compare
