#pragma once
/// Render meshes of body shapes (triangulated in the body frame, origin at the centre of mass)
/// and their skinned versions for bodies in the Particles representation: each template's mesh
/// is bound to its particles once (bridge::bindSkin) and deformed every frame
/// (bridge::skinVertices). CPU only: the renderer draws them, tests check them.

#include <chimera/bridge/skinning.h>
#include <chimera/hybrid/hybrid_world.h>

#include <array>
#include <cstdint>
#include <memory>
#include <unordered_map>
#include <vector>

namespace chimera::compare {

/// An indexed triangle mesh; triangles counter-clockwise seen from outside.
struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<std::array<std::uint32_t, 3>> triangles;
  bool empty() const { return triangles.empty(); }
};

/// The surface of `s` in its body frame: boxes with subdivided faces, spheres, capsules,
/// cylinders and cones as lathes, triangle meshes as given, compounds as their children.
/// Convex hulls have no mesh here (empty; the renderer draws their points).
TriangleMesh shapeMesh(const bridge::ShapeDesc& s);

/// `m` with every vertex moved by `pose` (body -> world).
TriangleMesh posed(const TriangleMesh& m, const Pose& pose);

/// Skinned meshes of live clusters, one binding per cluster template (kept while the template
/// is used by a body).
class ClusterSkins {
 public:
  /// World-space mesh of body `id` now, when it is in Particles and its template's shape has a
  /// mesh; null otherwise. Valid until the next call. Throws on a stale id.
  const TriangleMesh* skin(const HybridWorld& w, BodyId id);
  /// Drops the bindings of templates no body uses any more.
  void prune();
  /// Bindings held.
  std::size_t bindings() const { return entries_.size(); }

 private:
  struct Entry {
    std::shared_ptr<const bridge::ClusterTemplate> cluster;
    TriangleMesh rest;
    bridge::SkinBinding binding;
  };
  std::unordered_map<const bridge::ClusterTemplate*, Entry> entries_;
  TriangleMesh out_;
};

}  // namespace chimera::compare
