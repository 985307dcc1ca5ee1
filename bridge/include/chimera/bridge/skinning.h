#pragma once
/// A render mesh that follows a deforming cluster: each vertex bound to its nearest particles.
/// After links broke, the mesh is cut along them: each vertex is bound to particles still linked
/// to its nearest one (so to one connected component), triangles across a broken link or two
/// components are dropped, and each vertex turns with the fit of its own particles, so no
/// triangle stretches between fragments.

#include <chimera/bridge/cluster_template.h>

#include <array>
#include <cstdint>
#include <span>
#include <vector>

namespace chimera::bridge {

/// Binding of render vertices to particles (up to 4 influences per vertex).
struct SkinBinding {
  std::vector<std::array<std::uint32_t, 4>> particles;  ///< Influencing particles per vertex.
  std::vector<std::array<float, 4>> weights;            ///< Normalised weights (sum 1).
  std::vector<pbd::Vec3> offsets;  ///< Vertex minus weighted rest position, body frame, m.
  /// Component of each vertex (empty: the whole cluster is one; bindSkinCut fills it).
  std::vector<std::uint32_t> components;
};

/// Connected components of the cluster's links without the broken ones (indices into t.links):
/// a label per particle, numbered from 0 in order of each component's smallest particle index
/// (splitFragments' order). A template without links is one component. Throws chimera::Error
/// on a link index out of range.
std::vector<std::uint32_t> linkComponents(const ClusterTemplate& t,
                                          std::span<const std::uint32_t> brokenLinks);

/// Binds `restVertices` (body frame, origin at the centre of mass, like the template's rest
/// offsets) to their `influences` (1..4) nearest particles, with weights 1/(d + h)^2 where h
/// is half the particle radius. Throws chimera::Error on bad input.
SkinBinding bindSkin(const ClusterTemplate& t, std::span<const pbd::Vec3> restVertices,
                     int influences = 4);

/// Binds `restVertices` to a cluster whose links `brokenLinks` (indices into t.links) broke,
/// cutting the mesh along them: each vertex to its nearest particle p (ties: lowest index) and
/// to p's nearest neighbours still linked to it, up to `influences` (the weights sum to 1), so
/// a vertex never blends particles a crack separates. SkinBinding::components records p's
/// component (linkComponents). Throws chimera::Error on bad input.
SkinBinding bindSkinCut(const ClusterTemplate& t, std::span<const pbd::Vec3> restVertices,
                        std::span<const std::uint32_t> brokenLinks, int influences = 4);

/// The triangles of a cut binding that cross no crack: for each edge, both vertices are in one
/// component and their nearest particles are the same or not joined by a broken link. Throws
/// on a vertex or link index out of range.
std::vector<std::array<std::uint32_t, 3>> cutTriangles(
    const ClusterTemplate& t, const SkinBinding& b, std::span<const std::uint32_t> brokenLinks,
    std::span<const std::array<std::uint32_t, 3>> triangles);

/// The rotation of each component's rigid fit to `x`: the mass-weighted best rotation of its
/// rest offsets (about their centre of mass) onto its particles (about theirs), by polar
/// decomposition (Kabsch). A component with no rotation to see (a single particle) keeps the
/// value `out` had (e.g. the whole body's orientation). `out` has one element per component
/// (max label + 1). Throws on size mismatch or a label out of range.
void componentRotations(const ClusterTemplate& t, std::span<const std::uint32_t> components,
                        std::span<const pbd::Vec3> x, std::span<Quat> out);

/// Deformed vertex positions: out_k = sum_j w_kj x_j + R offset_k, with R the cluster's
/// orientation (fitCluster). A rigidly moving cluster gives exactly c + R v_rest.
/// Allocation-free; `out` must have as many elements as the binding has vertices.
void skinVertices(const SkinBinding& b, std::span<const pbd::Vec3> x, const Quat& rotation,
                  std::span<pbd::Vec3> out);

/// Skins a cut binding (bindSkinCut): out_k = sum_j w_kj x_j + R_k offset_k with R_k the rigid
/// fit of vertex k's own influences (mass-weighted Kabsch of their rest offsets onto x), so
/// pieces still hanging on a few links each keep their shape; when they do not fix a rotation
/// (fewer than three distinct particles, or collinear), R_k = rotations[b.components[k]] (e.g.
/// componentRotations). A rigidly moving cluster gives exactly c + R v_rest. Allocation-free.
void skinVerticesCut(const ClusterTemplate& t, const SkinBinding& b, std::span<const pbd::Vec3> x,
                     std::span<const Quat> rotations, std::span<pbd::Vec3> out);

/// The same with one rotation per component: vertex k turns its offset with
/// rotations[b.components[k]] (with rotations[0] when the binding has no components). Each
/// rigidly moving component gives exactly its own c + R v_rest. Allocation-free.
void skinVertices(const SkinBinding& b, std::span<const pbd::Vec3> x,
                  std::span<const Quat> rotations, std::span<pbd::Vec3> out);

}  // namespace chimera::bridge
