// Fragments of a broken cluster: connected components of the unbroken links (bridge/README.md,
// "Design", 4).
#include <chimera/bridge/fragments.h>

#include "mass_moments.h"

#include <algorithm>
#include <numeric>

namespace chimera::bridge {

using detail::fail;
using detail::Mat3d;

namespace {

std::uint32_t findRoot(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];  // path halving
    i = parent[i];
  }
  return i;
}

Fragment makeFragment(const ClusterTemplate& t, std::vector<std::uint32_t> ids,
                      std::span<const Vec3> x, std::span<const Vec3> v) {
  const float radius = t.settings.particleRadius;
  std::vector<Vec3> fx, fv;
  std::vector<float> fm;
  for (std::uint32_t i : ids) {
    fx.push_back(x[i]);
    fv.push_back(v[i]);
    fm.push_back(t.masses[i]);
  }
  const auto sums = detail::particleSums(fx, fv, fm);
  Mat3d second = Mat3d::Zero();
  for (std::size_t k = 0; k < fx.size(); ++k) {
    const Vec3d q = fx[k].cast<double>() - sums.com;
    second += double(fm[k]) * q * q.transpose();
  }
  const Vec3d spread = Eigen::SelfAdjointEigenSolver<Mat3d>(second).eigenvalues();
  const bool solid = fx.size() >= 4 && spread[0] > 1e-8 * spread[2];
  Mat3d inertia = second.trace() * Mat3d::Identity() - second;
  // A flat fragment has a vanishing principal moment: give every particle its own solid
  // sphere inertia so omega = I^-1 L stays finite (this only lowers the rigid kinetic energy).
  if (!solid) inertia += 0.4 * sums.mass * double(radius) * radius * Mat3d::Identity();
  const detail::Principal p = detail::principal(inertia);

  Fragment f;
  f.particles = std::move(ids);
  RigidState& s = f.state;
  s.mass = float(sums.mass);
  s.inertia = p.moments.cast<float>();
  s.position = sums.com.cast<float>();
  s.orientation = Quat(p.axes.cast<float>()).normalized();
  s.linearVelocity = (sums.momentum / sums.mass).cast<float>();
  s.angularVelocity =
      (p.axes * (p.axes.transpose() * sums.angularMomentum).cwiseQuotient(p.moments)).cast<float>();

  std::vector<Vec3> local(fx.size());
  for (std::size_t k = 0; k < fx.size(); ++k)
    local[k] = (p.axes.transpose() * (fx[k].cast<double>() - sums.com)).cast<float>();
  if (fx.size() == 1) {
    f.shape = ShapeDesc::sphere(radius);
  } else if (!solid) {
    std::vector<ShapeChild> balls;
    for (const Vec3& q : local)
      balls.push_back({Pose{q, Quat::Identity()}, ShapeDesc::sphere(radius)});
    f.shape = ShapeDesc::compound(std::move(balls));
  } else {
    f.shape = ShapeDesc::convexHull(local, radius);
    auto ct = std::make_shared<ClusterTemplate>();
    ct->shape = f.shape;
    ct->massProperties = s.massProperties();
    ct->settings = t.settings;
    // The pieces carry over (the seeds were in the parent's frame; the fragment's template
    // keeps each particle's piece and which links cross pieces, so it cracks along them again).
    ct->settings.preFracture.seeds.clear();
    ct->settings.preFracture.pieces = 0;
    if (!t.pieces.empty())
      for (std::uint32_t i : f.particles) ct->pieces.push_back(t.pieces[i]);
    ct->restOffsets = local;
    ct->masses = fm;
    // Every link inside the fragment, renumbered, rest lengths = their lengths at the split:
    // also the broken ones whose ends it still holds together (a crack that did not separate
    // it). The fragment is a solid (a rigid body): turned to particles again it must hold its
    // shape, not fold along cracks that no longer exist for it (bridge/README.md, "Fragments
    // are solid").
    std::vector<std::int64_t> newIndex(t.size(), -1);
    for (std::size_t k = 0; k < f.particles.size(); ++k) newIndex[f.particles[k]] = std::int64_t(k);
    for (std::size_t l = 0; l < t.links.size(); ++l) {
      const std::int64_t a = newIndex[t.links[l].a], b = newIndex[t.links[l].b];
      if (a < 0 || b < 0) continue;
      ct->links.push_back({std::uint32_t(a), std::uint32_t(b), (local[a] - local[b]).norm(),
                           t.links[l].acrossPieces});
    }
    f.cluster = std::move(ct);
  }

  detail::fillReport(f.report, sums, s);
  return f;
}

}  // namespace

std::vector<Fragment> splitFragments(const ClusterTemplate& t, std::span<const Vec3> x,
                                     std::span<const Vec3> v,
                                     std::span<const std::uint32_t> brokenLinks) {
  if (t.size() == 0) fail("splitFragments: the cluster has no particles");
  if (x.size() != t.size() || v.size() != t.size())
    fail("splitFragments: positions and velocities need ", t.size(), " elements, got ", x.size(),
         " and ", v.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!x[i].allFinite() || !v[i].allFinite())
      fail("splitFragments: particle ", i, " has a non-finite position or velocity");
  std::vector<bool> broken(t.links.size(), false);
  for (std::uint32_t l : brokenLinks) {
    if (l >= t.links.size())
      fail("splitFragments: brokenLinks contains ", l, ", the cluster has ", t.links.size(),
           " links");
    broken[l] = true;
  }
  std::vector<std::uint32_t> parent(t.size());
  std::iota(parent.begin(), parent.end(), 0u);
  for (std::size_t l = 0; l < t.links.size(); ++l) {
    if (broken[l]) continue;
    const std::uint32_t a = findRoot(parent, t.links[l].a), b = findRoot(parent, t.links[l].b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);  // smallest index is the root
  }
  // Pieces below the minimum size join their largest linked neighbour, smallest piece first;
  // the broken links between merged pieces are restored. Deterministic: sizes and first
  // particles decide, ties by first particle.
  const std::uint32_t minSize = t.settings.minFragmentParticles;
  const bool debris = t.settings.smallFragments == SmallFragments::Debris;
  if (minSize > 1 && !debris) {
    std::vector<std::uint32_t> size(t.size(), 0);
    for (std::uint32_t i = 0; i < t.size(); ++i) ++size[findRoot(parent, i)];
    // Only pieces still side by side merge: a broken link joins them while its length exceeds
    // its rest length by at most a particle diameter (pieces that flew apart stay apart; a hull
    // across the gap would cover whatever lies between).
    const float gap = 2.0f * t.settings.particleRadius;
    std::vector<char> near(t.links.size(), 0);
    for (std::size_t l = 0; l < t.links.size(); ++l)
      near[l] =
          broken[l] && (x[t.links[l].a] - x[t.links[l].b]).norm() <= t.links[l].restLength + gap;
    std::vector<std::uint32_t> best(t.size());
    for (;;) {
      // Each piece's largest linked neighbour (roots are first particles), in one pass.
      std::fill(best.begin(), best.end(), ~0u);
      for (std::size_t l = 0; l < t.links.size(); ++l) {
        if (!broken[l] || !near[l]) continue;
        const std::uint32_t a = findRoot(parent, t.links[l].a), b = findRoot(parent, t.links[l].b);
        if (a == b) continue;
        for (const auto& [self, other] : {std::pair{a, b}, std::pair{b, a}}) {
          std::uint32_t& k = best[self];
          if (k == ~0u || size[other] > size[k] || (size[other] == size[k] && other < k)) k = other;
        }
      }
      // The smallest piece below minSize that has one.
      std::uint32_t piece = ~0u;
      for (std::uint32_t i = 0; i < t.size(); ++i)
        if (findRoot(parent, i) == i && size[i] < minSize && best[i] != ~0u &&
            (piece == ~0u || size[i] < size[piece]))
          piece = i;
      if (piece == ~0u) break;
      const std::uint32_t into = best[piece];
      for (std::size_t l = 0; l < t.links.size(); ++l) {
        if (!broken[l]) continue;
        const std::uint32_t a = findRoot(parent, t.links[l].a), b = findRoot(parent, t.links[l].b);
        if (near[l] && ((a == piece && b == into) || (a == into && b == piece))) broken[l] = false;
      }
      const std::uint32_t r = std::min(piece, into);
      parent[std::max(piece, into)] = r;
      size[r] = size[piece] + size[into];
    }
  }
  // Components in order of their smallest particle index (deterministic).
  std::vector<std::int64_t> slot(t.size(), -1);
  std::vector<std::vector<std::uint32_t>> comps;
  for (std::uint32_t i = 0; i < t.size(); ++i) {
    const std::uint32_t r = findRoot(parent, i);
    if (slot[r] < 0) {
      slot[r] = std::int64_t(comps.size());
      comps.emplace_back();
    }
    comps[std::size_t(slot[r])].push_back(i);
  }
  std::vector<Fragment> out;
  out.reserve(comps.size());
  // Merge: a piece still under the minimum had no neighbour left to join (it flew apart; a
  // hull across the gap would cover whatever lies between): debris, like Debris mode, as long
  // as some piece reaches the minimum (a body is not turned to debris whole).
  bool anyLarge = false;
  for (const auto& c : comps) anyLarge = anyLarge || c.size() >= minSize;
  for (auto& c : comps) {
    const bool small = c.size() < minSize && (debris || (minSize > 1 && anyLarge));
    out.push_back(makeFragment(t, std::move(c), x, v));
    out.back().debris = small;
  }
  return out;
}

}  // namespace chimera::bridge
