// Render-mesh skinning to cluster particles.
#include <chimera/bridge/skinning.h>

#include "moments.h"

#include <algorithm>
#include <numeric>

namespace chimera::bridge {

using detail::fail;

SkinBinding bindSkin(const ClusterTemplate& t, std::span<const Vec3> restVertices, int influences) {
  if (influences < 1 || influences > 4)
    fail("bindSkin: influences must be in 1..4, got ", influences);
  if (t.size() == 0) fail("bindSkin: the cluster has no particles");
  const int k = std::min<int>(influences, int(t.size()));
  const double h = 0.5 * t.settings.particleRadius;
  SkinBinding b;
  b.particles.resize(restVertices.size());
  b.weights.resize(restVertices.size());
  b.offsets.resize(restVertices.size());
  std::vector<std::pair<double, std::uint32_t>> d(t.size());
  for (std::size_t vi = 0; vi < restVertices.size(); ++vi) {
    const Vec3& p = restVertices[vi];
    if (!p.allFinite()) fail("bindSkin: restVertices[", vi, "] is not finite: ", detail::str(p));
    for (std::uint32_t i = 0; i < t.size(); ++i)
      d[i] = {(t.restOffsets[i] - p).cast<double>().squaredNorm(), i};
    // Ties broken by index: deterministic.
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    double sum = 0;
    std::array<double, 4> w{0, 0, 0, 0};
    for (int j = 0; j < k; ++j) {
      w[j] = 1.0 / ((std::sqrt(d[j].first) + h) * (std::sqrt(d[j].first) + h));
      sum += w[j];
    }
    Vec3d centre = Vec3d::Zero();
    for (int j = 0; j < 4; ++j) {
      const std::uint32_t idx = j < k ? d[j].second : d[0].second;
      b.particles[vi][j] = idx;
      b.weights[vi][j] = float(w[j] / sum);
      centre += (w[j] / sum) * t.restOffsets[idx].cast<double>();
    }
    b.offsets[vi] = (p.cast<double>() - centre).cast<float>();
  }
  return b;
}

void skinVertices(const SkinBinding& b, std::span<const Vec3> x, const Quat& rotation,
                  std::span<Vec3> out) {
  if (out.size() != b.offsets.size())
    fail("skinVertices: out has ", out.size(), " elements, the binding ", b.offsets.size());
  const Mat3 r = rotation.normalized().toRotationMatrix();
  for (std::size_t vi = 0; vi < out.size(); ++vi) {
    Vec3 p = r * b.offsets[vi];
    for (int j = 0; j < 4; ++j) {
      const std::uint32_t idx = b.particles[vi][j];
      if (idx >= x.size()) fail("skinVertices: particle index ", idx, " >= ", x.size());
      p += b.weights[vi][j] * x[idx];
    }
    out[vi] = p;
  }
}

}  // namespace chimera::bridge
