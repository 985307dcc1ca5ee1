// The per-pair ignore list of collision filtering (hybrid/README.md, "Collision filtering"):
// body pairs that never touch, in Bullet (the pair cache's overlap filter) and in the particle
// world (owner pairs of groups and proxies), whichever representation each body is in.
#include "world_impl.h"

#include <algorithm>
#include <array>
#include <vector>

namespace chimera {

using detail::fail;

void HybridWorld::Impl::pushIgnoredPairs() {
  std::vector<std::array<std::uint32_t, 2>> pairs;
  pairs.reserve(ignoredPairs.size());
  for (std::uint64_t k : ignoredPairs) pairs.push_back({std::uint32_t(k >> 32), std::uint32_t(k)});
  particles.setIgnoredPairs(pairs);
}

void HybridWorld::ignoreCollision(BodyId a, BodyId b, bool ignore) {
  Impl& w = *impl_;
  const std::uint32_t ia = w.indexOf(a), ib = w.indexOf(b);
  if (ia == ib) fail("ignoreCollision: a and b are the same body (index ", ia, ")");
  const std::uint64_t key = detail::pairKey(ia, ib);
  const auto it = std::lower_bound(w.ignoredPairs.begin(), w.ignoredPairs.end(), key);
  const bool present = it != w.ignoredPairs.end() && *it == key;
  if (present == ignore) return;
  if (ignore)
    w.ignoredPairs.insert(it, key);
  else
    w.ignoredPairs.erase(it);
  w.pushIgnoredPairs();
  // Bullet asks the overlap filter only when a pair first overlaps: rebuilding the two bodies'
  // broadphase proxies drops a pair they already have (ignore) or lets it form again (restore).
  for (std::uint32_t k : {ia, ib}) {
    detail::Body& body = w.bodies[k];
    if (body.rep == Representation::Rigid && !body.rigid.quarantined)
      w.world->refreshBroadphaseProxy(body.rigid.body.get());
  }
}

bool HybridWorld::collisionIgnored(BodyId a, BodyId b) const {
  const Impl& w = *impl_;
  const std::uint32_t ia = w.indexOf(a), ib = w.indexOf(b);
  return std::binary_search(w.ignoredPairs.begin(), w.ignoredPairs.end(), detail::pairKey(ia, ib));
}

}  // namespace chimera
