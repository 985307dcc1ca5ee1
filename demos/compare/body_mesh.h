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
/// cylinders and cones as lathes, triangle meshes as given, convex hulls as their flat faces
/// grown by the margin (fragments: the hull of their particles, margin = particle radius),
/// compounds as their children (a flat fragment, isFlatFragment: the hull of its spheres' centres
/// grown by their radius).
TriangleMesh shapeMesh(const bridge::ShapeDesc& s);

/// True for a fracture fragment too flat for a hull (a compound of equal spheres, unrotated):
/// drawn, like hull fragments, as the convex hull of its particles grown by their radius.
bool isFlatFragment(const bridge::ShapeDesc& s);

/// `m` with every vertex moved by `pose` (body -> world).
TriangleMesh posed(const TriangleMesh& m, const Pose& pose);

/// Number of broken links of body `id`'s cluster (0 in Rigid, or without links). Throws on a
/// stale id.
std::uint32_t brokenLinkCount(const HybridWorld& w, BodyId id);

/// Skinned meshes of live clusters, one binding per cluster template (kept while the template
/// is used by a body), and one per body whose cluster has broken links: that body's mesh is cut
/// along them (bridge::bindSkinCut, cutTriangles, skinVerticesCut), so each fragment, and each
/// piece hanging on a few remaining links, has its own skin and no triangle spans a crack. A
/// cut binding is rebuilt when more links break. Where pieces still hang on a few unbroken
/// links and swing apart, triangles stretched past kMaxStretch x their rest edges are hidden.
class ClusterSkins {
 public:
  /// Longest a triangle edge of a cut skin may be drawn, times its rest length.
  static constexpr float kMaxStretch = 1.5f;
  /// World-space mesh of body `id` now, when it is in Particles and its template's shape has a
  /// mesh; null otherwise. Valid until the next call. Throws on a stale id.
  const TriangleMesh* skin(const HybridWorld& w, BodyId id);
  /// Drops the bindings of templates no body uses any more, and the cut bindings not asked for
  /// since the last prune.
  void prune();
  /// Bindings held (per template and per broken body).
  std::size_t bindings() const { return entries_.size() + cut_.size(); }
  /// Triangles of the last skin() kept by the cut along broken links (before hiding the
  /// stretched ones); equal to the mesh's count for an unbroken cluster.
  std::size_t cutTriangles() const { return cutCount_; }

 private:
  struct Entry {
    std::shared_ptr<const bridge::ClusterTemplate> cluster;
    TriangleMesh rest;
    bridge::SkinBinding binding;
  };
  struct Cut {
    BodyId body;
    pbd::GroupHandle group;
    std::vector<std::uint32_t> broken;      // link indices, ascending
    std::vector<std::uint32_t> components;  // per particle
    bridge::SkinBinding binding;
    std::vector<std::array<std::uint32_t, 3>> triangles;  // within one component
    std::vector<Quat> rotations;                          // per component, this frame
    bool used = true;
  };
  std::unordered_map<const bridge::ClusterTemplate*, Entry> entries_;
  std::vector<Cut> cut_;
  std::vector<std::uint32_t> broken_;  // scratch
  TriangleMesh out_;
  std::size_t cutCount_ = 0;
};

}  // namespace chimera::compare
