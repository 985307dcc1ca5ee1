// The per-proxy pair lists of ProxyPairCache (pair_cache.h).
#include "pair_cache.h"

#include <algorithm>
#include <limits>

namespace chimera::detail {

namespace {

std::size_t hashOf(const btBroadphaseProxy* p) {
  // Fibonacci hashing of the address (lookups only: any spread will do).
  return std::size_t((std::uint64_t(reinterpret_cast<std::uintptr_t>(p)) >> 4) *
                     0x9E3779B97F4A7C15ull);
}

}  // namespace

btBroadphasePair* ProxyPairCache::addOverlappingPair(btBroadphaseProxy* proxy0,
                                                     btBroadphaseProxy* proxy1) {
  const int before = getNumOverlappingPairs();
  btBroadphasePair* pair = btHashedOverlappingPairCache::addOverlappingPair(proxy0, proxy1);
  // A new pair is appended to the array; an existing one is returned unchanged.
  if (getNumOverlappingPairs() > before) {
    links_.emplace_back();
    link(std::int32_t(before));
  }
  return pair;
}

void* ProxyPairCache::removeOverlappingPair(btBroadphaseProxy* proxy0, btBroadphaseProxy* proxy1,
                                            btDispatcher* dispatcher) {
  const btBroadphasePair* pair = findPair(proxy0, proxy1);
  if (pair == nullptr)
    return btHashedOverlappingPairCache::removeOverlappingPair(proxy0, proxy1, dispatcher);
  const auto index = std::int32_t(pair - &getOverlappingPairArray()[0]);
  const std::int32_t last = getNumOverlappingPairs() - 1;
  unlink(index);
  // The base frees the pair's algorithm, then moves the last pair into the freed slot.
  void* user = btHashedOverlappingPairCache::removeOverlappingPair(proxy0, proxy1, dispatcher);
  if (index != last) move(last, index);
  links_.pop_back();
  return user;
}

void ProxyPairCache::cleanProxyFromPairs(btBroadphaseProxy* proxy, btDispatcher* dispatcher) {
  scratch_.clear();
  for (std::int32_t n = head(proxy); n >= 0; n = links_[std::size_t(n / 2)].next[n % 2])
    scratch_.push_back(n / 2);
  std::sort(scratch_.begin(), scratch_.end());
  btBroadphasePairArray& pairs = getOverlappingPairArray();
  for (std::int32_t i : scratch_) cleanOverlappingPair(pairs[i], dispatcher);
}

void ProxyPairCache::removeOverlappingPairsContainingProxy(btBroadphaseProxy* proxy,
                                                           btDispatcher* dispatcher) {
  // Bullet walks the array upward and removes each pair holding the proxy where it stands (the
  // last pair moves into its slot and is looked at next): it always removes the proxy's pair of
  // smallest index. Lists are short (a body's contacts), so the minimum is searched each time.
  btBroadphasePairArray& pairs = getOverlappingPairArray();
  for (std::int32_t n = head(proxy); n >= 0; n = head(proxy)) {
    std::int32_t lowest = std::numeric_limits<std::int32_t>::max();
    for (; n >= 0; n = links_[std::size_t(n / 2)].next[n % 2]) lowest = std::min(lowest, n / 2);
    btBroadphasePair& p = pairs[lowest];
    removeOverlappingPair(p.m_pProxy0, p.m_pProxy1, dispatcher);
  }
}

std::size_t ProxyPairCache::pairCountOf(const btBroadphaseProxy* proxy) const {
  std::size_t count = 0;
  for (std::int32_t n = head(proxy); n >= 0; n = links_[std::size_t(n / 2)].next[n % 2]) ++count;
  return count;
}

bool ProxyPairCache::consistent() const {
  const btBroadphasePairArray& pairs = getOverlappingPairArray();
  if (links_.size() != std::size_t(pairs.size())) return false;
  std::size_t nodes = 0;
  for (const Entry& e : heads_) {
    if (e.proxy == nullptr) continue;
    std::int32_t prev = -1;
    for (std::int32_t n = e.head; n >= 0; n = links_[std::size_t(n / 2)].next[n % 2]) {
      if (n / 2 >= pairs.size() || proxyOf(n) != e.proxy) return false;
      if (links_[std::size_t(n / 2)].prev[n % 2] != prev) return false;
      prev = n;
      if (++nodes > 2 * links_.size()) return false;  // a cycle
    }
  }
  if (nodes != 2 * links_.size()) return false;
  for (int i = 0; i < pairs.size(); ++i)
    for (const btBroadphaseProxy* p : {pairs[i].m_pProxy0, pairs[i].m_pProxy1}) {
      bool found = false;
      for (std::int32_t n = head(p); n >= 0 && !found; n = links_[std::size_t(n / 2)].next[n % 2])
        found = n / 2 == i;
      if (!found) return false;
    }
  return true;
}

const btBroadphaseProxy* ProxyPairCache::proxyOf(std::int32_t node) const {
  const btBroadphasePair& p = getOverlappingPairArray()[node / 2];
  return node % 2 == 0 ? p.m_pProxy0 : p.m_pProxy1;
}

void ProxyPairCache::link(std::int32_t pair) {
  for (int side = 0; side < 2; ++side) {
    const std::int32_t node = 2 * pair + side;
    const btBroadphaseProxy* proxy = proxyOf(node);
    const std::int32_t first = head(proxy);
    Links& l = links_[std::size_t(pair)];
    l.prev[side] = -1;
    l.next[side] = first;
    if (first >= 0) links_[std::size_t(first / 2)].prev[first % 2] = node;
    setHead(proxy, node);
  }
}

void ProxyPairCache::unlink(std::int32_t pair) {
  for (int side = 0; side < 2; ++side) {
    const Links& l = links_[std::size_t(pair)];
    const std::int32_t prev = l.prev[side], next = l.next[side];
    if (prev >= 0)
      links_[std::size_t(prev / 2)].next[prev % 2] = next;
    else
      setHead(proxyOf(2 * pair + side), next);
    if (next >= 0) links_[std::size_t(next / 2)].prev[next % 2] = prev;
  }
}

void ProxyPairCache::move(std::int32_t from, std::int32_t to) {
  // The pair array already holds the moved pair at `to`: proxyOf(2 * to + side) is its proxy.
  links_[std::size_t(to)] = links_[std::size_t(from)];
  for (int side = 0; side < 2; ++side) {
    const Links& l = links_[std::size_t(to)];
    const std::int32_t node = 2 * to + side;
    if (l.prev[side] >= 0)
      links_[std::size_t(l.prev[side] / 2)].next[l.prev[side] % 2] = node;
    else
      setHead(proxyOf(node), node);
    if (l.next[side] >= 0) links_[std::size_t(l.next[side] / 2)].prev[l.next[side] % 2] = node;
  }
}

std::size_t ProxyPairCache::slotOf(const btBroadphaseProxy* proxy) const {
  const std::size_t mask = heads_.size() - 1;
  std::size_t s = hashOf(proxy) & mask;
  while (heads_[s].proxy != nullptr && heads_[s].proxy != proxy) s = (s + 1) & mask;
  return s;
}

std::int32_t ProxyPairCache::head(const btBroadphaseProxy* proxy) const {
  if (heads_.empty()) return -1;
  const Entry& e = heads_[slotOf(proxy)];
  return e.proxy == proxy ? e.head : -1;
}

void ProxyPairCache::setHead(const btBroadphaseProxy* proxy, std::int32_t node) {
  if (node >= 0) {
    // At most half full: grow (rehash) before inserting a new proxy.
    if (2 * (headCount_ + 1) > heads_.size()) {
      std::vector<Entry> old(std::max<std::size_t>(64, 2 * heads_.size()));
      old.swap(heads_);
      for (const Entry& e : old)
        if (e.proxy != nullptr) heads_[slotOf(e.proxy)] = e;
    }
    Entry& e = heads_[slotOf(proxy)];
    if (e.proxy == nullptr) ++headCount_;
    e = {proxy, node};
    return;
  }
  if (heads_.empty()) return;
  // Backward-shift deletion: later entries of the probe run move up so no lookup stops early.
  const std::size_t mask = heads_.size() - 1;
  std::size_t hole = slotOf(proxy);
  if (heads_[hole].proxy != proxy) return;
  --headCount_;
  for (std::size_t s = (hole + 1) & mask; heads_[s].proxy != nullptr; s = (s + 1) & mask) {
    const std::size_t home = hashOf(heads_[s].proxy) & mask;
    // Entry s may fill the hole when its home is not in the cyclic range (hole, s].
    const bool between = hole <= s ? (hole < home && home <= s) : (hole < home || home <= s);
    if (!between) {
      heads_[hole] = heads_[s];
      hole = s;
    }
  }
  heads_[hole] = Entry{};
}

}  // namespace chimera::detail
