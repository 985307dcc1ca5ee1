// Render-mesh skinning to cluster particles.
#include <chimera/bridge/skinning.h>

#include "mass_moments.h"

#include <Eigen/SVD>

#include <algorithm>
#include <numeric>

namespace chimera::bridge {

using detail::fail;

namespace {

// Union-find root with path halving.
std::uint32_t root(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

// bindSkin; with `components` (one label per particle) each vertex is bound within the
// component of its nearest particle only.
// Particles linked to each particle by an unbroken link (cut bindings).
using Neighbours = std::vector<std::vector<std::uint32_t>>;

SkinBinding bindImpl(const ClusterTemplate& t, std::span<const Vec3> restVertices,
                     std::span<const std::uint32_t> components, const Neighbours* intact,
                     int influences) {
  if (influences < 1 || influences > 4)
    fail("bindSkin: influences must be in 1..4, got ", influences);
  if (t.size() == 0) fail("bindSkin: the cluster has no particles");
  const bool cut = !components.empty();
  if (cut && components.size() != t.size())
    fail("bindSkin: components has ", components.size(), " labels, the cluster ", t.size(),
         " particles");
  const double h = 0.5 * t.settings.particleRadius;
  SkinBinding b;
  b.particles.resize(restVertices.size());
  b.weights.resize(restVertices.size());
  b.offsets.resize(restVertices.size());
  if (cut) b.components.resize(restVertices.size());
  std::vector<std::pair<double, std::uint32_t>> d(t.size());
  for (std::size_t vi = 0; vi < restVertices.size(); ++vi) {
    const Vec3& p = restVertices[vi];
    if (!p.allFinite()) fail("bindSkin: restVertices[", vi, "] is not finite: ", detail::str(p));
    for (std::uint32_t i = 0; i < t.size(); ++i)
      d[i] = {(t.restOffsets[i] - p).cast<double>().squaredNorm(), i};
    auto end = d.end();
    if (cut) {
      // The nearest particle (ties: lowest index) picks the component; keep only it and the
      // particles still linked to it.
      const auto nearest = *std::min_element(d.begin(), d.end());
      const std::uint32_t p0 = nearest.second;
      b.components[vi] = components[p0];
      const std::vector<std::uint32_t>& n = (*intact)[p0];
      end = std::partition(d.begin(), d.end(), [&](const auto& e) {
        return e.second == p0 || std::find(n.begin(), n.end(), e.second) != n.end();
      });
    }
    const int k = std::min<int>(influences, int(end - d.begin()));
    // Ties broken by index: deterministic.
    std::partial_sort(d.begin(), d.begin() + k, end);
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

}  // namespace

std::vector<std::uint32_t> linkComponents(const ClusterTemplate& t,
                                          std::span<const std::uint32_t> brokenLinks) {
  const auto n = std::uint32_t(t.size());
  std::vector<std::uint32_t> label(n, 0);
  std::vector<char> broken(t.links.size(), 0);
  for (std::size_t k = 0; k < brokenLinks.size(); ++k) {
    if (brokenLinks[k] >= t.links.size())
      fail("linkComponents: brokenLinks[", k, "] = ", brokenLinks[k], " >= ", t.links.size(),
           " links");
    broken[brokenLinks[k]] = 1;
  }
  if (t.links.empty()) return label;
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  for (std::size_t l = 0; l < t.links.size(); ++l) {
    if (broken[l]) continue;
    const std::uint32_t a = root(parent, t.links[l].a), b = root(parent, t.links[l].b);
    // The smaller index becomes the root: roots are each component's smallest particle.
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<std::uint32_t> rootLabel(n, ~0u);
  std::uint32_t next = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    const std::uint32_t r = root(parent, i);
    if (rootLabel[r] == ~0u) rootLabel[r] = next++;
    label[i] = rootLabel[r];
  }
  return label;
}

SkinBinding bindSkin(const ClusterTemplate& t, std::span<const Vec3> restVertices, int influences) {
  return bindImpl(t, restVertices, {}, nullptr, influences);
}

namespace {

std::pair<std::uint32_t, std::uint32_t> pairKey(std::uint32_t p, std::uint32_t q) {
  return {std::min(p, q), std::max(p, q)};
}

std::vector<char> brokenMask(const ClusterTemplate& t, std::span<const std::uint32_t> brokenLinks,
                             const char* who) {
  std::vector<char> broken(t.links.size(), 0);
  for (std::size_t k = 0; k < brokenLinks.size(); ++k) {
    if (brokenLinks[k] >= t.links.size())
      fail(who, ": brokenLinks[", k, "] = ", brokenLinks[k], " >= ", t.links.size(), " links");
    broken[brokenLinks[k]] = 1;
  }
  return broken;
}

}  // namespace

SkinBinding bindSkinCut(const ClusterTemplate& t, std::span<const Vec3> restVertices,
                        std::span<const std::uint32_t> brokenLinks, int influences) {
  const std::vector<char> broken = brokenMask(t, brokenLinks, "bindSkinCut");
  const std::vector<std::uint32_t> components = linkComponents(t, brokenLinks);
  Neighbours intact(t.size());
  for (std::size_t l = 0; l < t.links.size(); ++l)
    if (!broken[l]) {
      intact[t.links[l].a].push_back(t.links[l].b);
      intact[t.links[l].b].push_back(t.links[l].a);
    }
  return bindImpl(t, restVertices, components, &intact, influences);
}

std::vector<std::array<std::uint32_t, 3>> cutTriangles(
    const ClusterTemplate& t, const SkinBinding& b, std::span<const std::uint32_t> brokenLinks,
    std::span<const std::array<std::uint32_t, 3>> triangles) {
  const std::vector<char> broken = brokenMask(t, brokenLinks, "cutTriangles");
  // Broken links by particle pair, sorted for lookup.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> cracks;
  for (std::size_t l = 0; l < t.links.size(); ++l)
    if (broken[l]) cracks.push_back(pairKey(t.links[l].a, t.links[l].b));
  std::sort(cracks.begin(), cracks.end());
  auto crack = [&](std::uint32_t p, std::uint32_t q) {
    return p != q && std::binary_search(cracks.begin(), cracks.end(), pairKey(p, q));
  };
  std::vector<std::array<std::uint32_t, 3>> out;
  out.reserve(triangles.size());
  for (std::size_t k = 0; k < triangles.size(); ++k) {
    const auto& tri = triangles[k];
    for (std::uint32_t v : tri)
      if (v >= b.offsets.size())
        fail("cutTriangles: triangles[", k, "] has vertex ", v, " >= ", b.offsets.size());
    bool keep = true;
    for (int e = 0; e < 3 && keep; ++e) {
      const std::uint32_t u = tri[e], v = tri[(e + 1) % 3];
      if (!b.components.empty() && b.components[u] != b.components[v]) keep = false;
      if (crack(b.particles[u][0], b.particles[v][0])) keep = false;
    }
    if (keep) out.push_back(tri);
  }
  return out;
}

void componentRotations(const ClusterTemplate& t, std::span<const std::uint32_t> components,
                        std::span<const Vec3> x, std::span<Quat> out) {
  if (components.size() != t.size() || x.size() != t.size())
    fail("componentRotations: ", components.size(), " labels and ", x.size(),
         " positions for a cluster of ", t.size(), " particles");
  const std::size_t n = out.size();
  struct Sums {
    double m = 0;
    Vec3d x = Vec3d::Zero(), r = Vec3d::Zero();
    Eigen::Matrix3d xr = Eigen::Matrix3d::Zero();
  };
  std::vector<Sums> sums(n);
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (components[i] >= n)
      fail("componentRotations: components[", i, "] = ", components[i], " >= ", n, " outputs");
    Sums& s = sums[components[i]];
    const double m = t.masses[i];
    const Vec3d xi = x[i].cast<double>(), ri = t.restOffsets[i].cast<double>();
    s.m += m;
    s.x += m * xi;
    s.r += m * ri;
    s.xr += m * xi * ri.transpose();
  }
  for (std::size_t c = 0; c < n; ++c) {
    const Sums& s = sums[c];
    if (!(s.m > 0)) continue;
    // A = sum m (x - cx)(r - cr)^T; R = U diag(1, 1, det(U V^T)) V^T.
    const Eigen::Matrix3d a = s.xr - s.x * s.r.transpose() / s.m;
    if (!(a.norm() > 1e-12)) continue;  // one particle: no rotation to see, out[c] kept
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
    out[c] = Quat(r.cast<float>()).normalized();
  }
}

void skinVertices(const SkinBinding& b, std::span<const Vec3> x, const Quat& rotation,
                  std::span<Vec3> out) {
  skinVertices(b, x, std::span<const Quat>(&rotation, 1), out);
}

void skinVertices(const SkinBinding& b, std::span<const Vec3> x, std::span<const Quat> rotations,
                  std::span<Vec3> out) {
  if (out.size() != b.offsets.size())
    fail("skinVertices: out has ", out.size(), " elements, the binding ", b.offsets.size());
  if (rotations.empty()) fail("skinVertices: no rotation");
  if (!b.components.empty() && b.components.size() != out.size())
    fail("skinVertices: the binding has ", b.components.size(), " components for ", out.size(),
         " vertices");
  for (std::size_t vi = 0; vi < out.size(); ++vi) {
    const std::uint32_t c = b.components.empty() ? 0 : b.components[vi];
    if (c >= rotations.size())
      fail("skinVertices: component ", c, " >= ", rotations.size(), " rotations");
    Vec3 p = rotations[c].normalized() * b.offsets[vi];
    for (int j = 0; j < 4; ++j) {
      const std::uint32_t idx = b.particles[vi][j];
      if (idx >= x.size()) fail("skinVertices: particle index ", idx, " >= ", x.size());
      p += b.weights[vi][j] * x[idx];
    }
    out[vi] = p;
  }
}

void skinVerticesCut(const ClusterTemplate& t, const SkinBinding& b, std::span<const Vec3> x,
                     std::span<const Quat> rotations, std::span<Vec3> out) {
  if (out.size() != b.offsets.size() || b.components.size() != b.offsets.size())
    fail("skinVerticesCut: out has ", out.size(), " elements, the binding ", b.offsets.size(),
         " vertices and ", b.components.size(), " components");
  if (x.size() != t.size())
    fail("skinVerticesCut: ", x.size(), " positions for a cluster of ", t.size(), " particles");
  for (std::size_t vi = 0; vi < out.size(); ++vi) {
    const std::uint32_t c = b.components[vi];
    if (c >= rotations.size())
      fail("skinVerticesCut: component ", c, " >= ", rotations.size(), " rotations");
    // Rigid fit of the vertex's own influences (distinct particles, mass-weighted).
    double m = 0;
    Vec3d cx = Vec3d::Zero(), cr = Vec3d::Zero();
    Eigen::Matrix3d xr = Eigen::Matrix3d::Zero();
    int distinct = 0;
    Vec3 p = Vec3::Zero();
    for (int j = 0; j < 4; ++j) {
      const std::uint32_t idx = b.particles[vi][j];
      if (idx >= x.size()) fail("skinVerticesCut: particle index ", idx, " >= ", x.size());
      p += b.weights[vi][j] * x[idx];
      bool seen = false;
      for (int k = 0; k < j; ++k) seen = seen || b.particles[vi][k] == idx;
      if (seen) continue;
      ++distinct;
      const double mi = t.masses[idx];
      const Vec3d xi = x[idx].cast<double>(), ri = t.restOffsets[idx].cast<double>();
      m += mi;
      cx += mi * xi;
      cr += mi * ri;
      xr += mi * xi * ri.transpose();
    }
    Quat r = rotations[c];
    if (distinct >= 3) {
      const Eigen::Matrix3d a = xr - cx * cr.transpose() / m;
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(a, Eigen::ComputeFullU | Eigen::ComputeFullV);
      // Two independent directions fix the rotation (a plane of particles does).
      if (svd.singularValues()(1) > 1e-6 * svd.singularValues()(0)) {
        Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
        d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
        r = Quat((svd.matrixU() * d * svd.matrixV().transpose()).cast<float>());
      }
    }
    out[vi] = p + r.normalized() * b.offsets[vi];
  }
}

}  // namespace chimera::bridge
