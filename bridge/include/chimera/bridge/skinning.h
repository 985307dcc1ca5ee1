#pragma once
/// A render mesh that follows a deforming cluster: each vertex bound to its nearest particles.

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
};

/// Binds `restVertices` (body frame, origin at the centre of mass, like the template's rest
/// offsets) to their `influences` (1..4) nearest particles, with weights 1/(d + h)^2 where h
/// is half the particle radius. Throws chimera::Error on bad input.
SkinBinding bindSkin(const ClusterTemplate& t, std::span<const pbd::Vec3> restVertices,
                     int influences = 4);

/// Deformed vertex positions: out_k = sum_j w_kj x_j + R offset_k, with R the cluster's
/// orientation (fitCluster). A rigidly moving cluster gives exactly c + R v_rest.
/// Allocation-free; `out` must have as many elements as the binding has vertices.
void skinVertices(const SkinBinding& b, std::span<const pbd::Vec3> x, const Quat& rotation,
                  std::span<pbd::Vec3> out);

}  // namespace chimera::bridge
