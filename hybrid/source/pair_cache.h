#pragma once
// Bullet's hashed overlapping-pair cache with a list of pairs per proxy, so that removing a
// body from the world costs O(its pairs) instead of O(all pairs of the world).
//
// Bullet's btHashedOverlappingPairCache finds the pairs of a removed proxy by walking every pair
// of the world, twice (cleanProxyFromPairs, then removeOverlappingPairsContainingProxy from the
// broadphase's destroyProxy): at 1000 resting boxes that walk was most of a switch to particles.
// This cache keeps Bullet's pair array, hash table and swap-with-last removal untouched (it
// calls the base class for every change) and adds, per pair, its place in two doubly linked
// lists, one per proxy. The two per-proxy operations visit that proxy's pairs in the order
// Bullet's walk would (ascending pair index), so the pair array, the order in which collision
// algorithms are freed and the dispatcher's manifold order stay exactly Bullet's: a world
// using it evolves bit for bit as one using btHashedOverlappingPairCache (hybrid/README.md,
// "Switch cost"; tests/hybrid/test_pair_cache.cpp).

#include <btBulletCollisionCommon.h>

#include <cstdint>
#include <vector>

namespace chimera::detail {

class ProxyPairCache : public btHashedOverlappingPairCache {
 public:
  ProxyPairCache() = default;
  ProxyPairCache(const ProxyPairCache&) = delete;
  ProxyPairCache& operator=(const ProxyPairCache&) = delete;

  btBroadphasePair* addOverlappingPair(btBroadphaseProxy* proxy0,
                                       btBroadphaseProxy* proxy1) override;
  void* removeOverlappingPair(btBroadphaseProxy* proxy0, btBroadphaseProxy* proxy1,
                              btDispatcher* dispatcher) override;
  // The pairs of `proxy` in ascending index: the order of Bullet's walk over all pairs.
  void cleanProxyFromPairs(btBroadphaseProxy* proxy, btDispatcher* dispatcher) override;
  void removeOverlappingPairsContainingProxy(btBroadphaseProxy* proxy,
                                             btDispatcher* dispatcher) override;

  // How many pairs hold `proxy` (its list's length; tests check it against the pair array).
  std::size_t pairCountOf(const btBroadphaseProxy* proxy) const;
  // Every list consistent with the pair array: each pair is in its two proxies' lists once,
  // the links are mutual, and no list holds anything else (tests).
  bool consistent() const;

 private:
  // Node n = 2 * pair index + side; side 0 is the pair's m_pProxy0, side 1 its m_pProxy1.
  struct Links {
    std::int32_t prev[2] = {-1, -1};
    std::int32_t next[2] = {-1, -1};
  };
  void link(std::int32_t pair);
  void unlink(std::int32_t pair);
  void move(std::int32_t from, std::int32_t to);  // the base moved pair `from` into slot `to`
  const btBroadphaseProxy* proxyOf(std::int32_t node) const;

  // Open-addressing map (linear probing, power-of-two capacity, backward-shift deletion) from a
  // proxy to the first node of its list; only proxies with pairs are in it. Lookups only (never
  // iterated), so the hash of a pointer cannot change any result.
  std::int32_t head(const btBroadphaseProxy* proxy) const;
  void setHead(const btBroadphaseProxy* proxy, std::int32_t node);  // -1: erase
  std::size_t slotOf(const btBroadphaseProxy* proxy) const;

  std::vector<Links> links_;  // parallel to the pair array
  struct Entry {
    const btBroadphaseProxy* proxy = nullptr;
    std::int32_t head = -1;
  };
  std::vector<Entry> heads_;
  std::size_t headCount_ = 0;
  std::vector<std::int32_t> scratch_;  // cleanProxyFromPairs: pair indices
};

}  // namespace chimera::detail
