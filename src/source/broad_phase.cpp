// Broad phase: contact candidates once per step (particle pairs, colliders, rigid proxies).
#include <algorithm>
#include <bit>

#include "world_state.h"

namespace chimera::pbd {

namespace {
// First particles per chunk of the threaded pair search (fixed: the chunks, and so the merged
// order, never depend on the thread count).
constexpr std::uint32_t kPairGrain = 1024;

bool sameBits(const Material& a, const Material& b) {
  return std::bit_cast<std::uint32_t>(a.staticFriction) ==
             std::bit_cast<std::uint32_t>(b.staticFriction) &&
         std::bit_cast<std::uint32_t>(a.kineticFriction) ==
             std::bit_cast<std::uint32_t>(b.kineticFriction) &&
         std::bit_cast<std::uint32_t>(a.restitution) == std::bit_cast<std::uint32_t>(b.restitution);
}
}  // namespace

void ParticleWorld::Impl::findCandidates(float dt) {
  const std::size_t n = x.size();
  float vmax = 0.0f, rmax = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    if (w[i] > 0.0f) vmax = std::max(vmax, v[i].norm());
    rmax = std::max(rmax, radius[i]);
  }
  // Anything a particle can travel within the step, both partners moving.
  const float travel = (vmax + settings.gravity.norm() * dt) * dt;
  const float margin = settings.contactMargin + 2.0f * travel;

  pairs.clear();
  // Pairs need two groups that collide with groups. When all of those have one filter that
  // collides with itself and no owner pairs are ignored, every pair of different groups is
  // accepted: the test below then reads no group record (two random reads per candidate, a
  // cache miss each in a world of 100k grains). The same for one material in the contacts.
  std::uint32_t colliding = 0;
  bool oneFilter = true;
  const CollisionFilter* first = nullptr;
  oneMaterial = !groups.empty();
  for (const GroupRec& g : groups) {
    oneMaterial = oneMaterial && sameBits(g.material, groups.front().material);
    if (!g.collideGroups) continue;
    ++colliding;
    if (first == nullptr) first = &g.filter;
    oneFilter = oneFilter && g.filter == *first;
  }
  if (oneMaterial) sharedMaterial = groups.front().material;
  const bool acceptAll =
      oneFilter && first != nullptr && first->collides(*first) && ignoredPairs.empty();
  if (colliding > 1) {
    hash.build(x, hashActive, 2.0f * rmax + margin);
    auto accept = [this, acceptAll](std::uint32_t a, std::uint32_t b) {
      if (owner[a] == owner[b] || !(w[a] > 0.0f || w[b] > 0.0f)) return false;
      if (acceptAll) return true;
      return groups[owner[a]].filter.collides(groups[owner[b]].filter) &&
             !ignored(groups[owner[a]].owner, groups[owner[b]].owner);
    };
    const std::uint32_t count = static_cast<std::uint32_t>(n);
    if (jobs() == nullptr || count <= kPairGrain) {
      hash.findPairs(x, radius, margin, 0, count, accept, pairs);
    } else {
      // Each chunk of first particles fills its own list; the lists joined in chunk order
      // are what the one-thread search gives (src/README.md, "Threads").
      const std::uint32_t chunks = (count + kPairGrain - 1) / kPairGrain;
      if (pairChunks.size() < chunks) pairChunks.resize(chunks);
      parallelFor(0, count, kPairGrain, [&](std::uint32_t b, std::uint32_t e) {
        std::vector<detail::CandidatePair>& out = pairChunks[b / kPairGrain];
        out.clear();
        hash.findPairs(x, radius, margin, b, e, accept, out);
      });
      std::size_t total = 0;
      for (std::uint32_t c = 0; c < chunks; ++c) total += pairChunks[c].size();
      pairs.resize(total);
      std::size_t at = 0;
      for (std::uint32_t c = 0; c < chunks; ++c) {
        std::copy(pairChunks[c].begin(), pairChunks[c].end(), pairs.begin() + at);
        at += pairChunks[c].size();
      }
    }
  }
  // Pairs with a sensor group are only tested for overlap at the end of the step.
  sensorPairs.clear();
  if (sensorGroups > 0 && !pairs.empty()) {
    std::size_t kept = 0;
    for (const detail::CandidatePair& p : pairs) {
      if (groups[owner[p.a]].sensor || groups[owner[p.b]].sensor)
        sensorPairs.push_back(p);
      else
        pairs[kept++] = p;
    }
    pairs.resize(kept);
  }

  // A bounding sphere per group: a shape whose distance from its centre exceeds its radius
  // plus the reach cannot touch any of its particles (distances are 1-Lipschitz), so far
  // shapes cost one distance per group instead of one per particle.
  groupCentre.resize(groups.size());
  groupRadius.resize(groups.size());
  for (std::size_t k = 0; k < groups.size(); ++k) {
    Aabb box;
    float rg = 0.0f;
    for (std::uint32_t i = groups[k].particles.first; i < groups[k].particles.end(); ++i) {
      box.min = box.min.cwiseMin(x[i]);
      box.max = box.max.cwiseMax(x[i]);
      rg = std::max(rg, radius[i]);
    }
    groupCentre[k] = 0.5f * (box.min + box.max);
    groupRadius[k] = 0.5f * (box.max - box.min).norm() + rg + settings.contactMargin + travel;
  }

  statics.clear();
  sensorStatics.clear();
  for (std::uint32_t c = 0; c < colliders.size(); ++c) {
    if (!colliders[c].alive) continue;
    const Collider& col = colliders[c].collider;
    for (std::size_t k = 0; k < groups.size(); ++k) {
      const GroupRec& g = groups[k];
      if (!g.collideColliders || !g.filter.collides(col.filter)) continue;
      if (closestSurface(col, col.pose, groupCentre[k], groupRadius[k]).distance >= groupRadius[k])
        continue;
      for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
        if (w[i] <= 0.0f) continue;
        const float reach = radius[i] + settings.contactMargin + travel;
        if (closestSurface(col, col.pose, x[i], reach).distance < reach)
          (g.sensor || col.sensor ? sensorStatics : statics).push_back({i, c});
      }
    }
  }
  proxyCands.clear();
  sensorProxyCands.clear();
  for (std::uint32_t k = 0; k < proxies.size(); ++k) {
    const ProxyRec& pr = proxies[k];
    if (!pr.alive) continue;
    const float spin = pr.omega.norm();
    for (std::uint32_t sh = 0; sh < pr.shapes.size(); ++sh) {
      const Pose world = worldPose(pr.pose, pr.shapes[sh].pose);
      for (std::size_t gk = 0; gk < groups.size(); ++gk) {
        const GroupRec& g = groups[gk];
        if (!g.collideProxies || !g.filter.collides(pr.filter) || ignored(g.owner, pr.owner))
          continue;
        // Both move: the particle up to `travel`, the body's point there up to
        // (|v| + |omega| |x - c|) dt.
        const float groupReach =
            groupRadius[gk] +
            (pr.v.norm() + spin * ((groupCentre[gk] - pr.pose.position).norm() + groupRadius[gk])) *
                dt;
        if (closestSurface(pr.shapes[sh], world, groupCentre[gk], groupReach).distance >=
            groupReach)
          continue;
        for (std::uint32_t i = g.particles.first; i < g.particles.end(); ++i) {
          if (w[i] <= 0.0f) continue;
          const float bodyTravel = (pr.v.norm() + spin * (x[i] - pr.pose.position).norm()) * dt;
          const float reach = radius[i] + settings.contactMargin + travel + bodyTravel;
          if (closestSurface(pr.shapes[sh], world, x[i]).distance < reach)
            (g.sensor || pr.sensor ? sensorProxyCands : proxyCands).push_back({i, k, sh});
        }
      }
    }
  }
  // Candidates are new each step: no warm start carries over from the last one.
  const std::size_t candidates = pairs.size() + statics.size() + proxyCands.size();
  // Geometric growth by a quarter (makeRoom): a pile that keeps settling finds a few more
  // candidates now and then, and an exact-size reallocation each time would allocate in steady
  // steps.
  makeRoom(warmIndex, candidates);
  warmIndex.resize(candidates);
  warmPrev.clear();
}

}  // namespace chimera::pbd
