#pragma once
/// Stable handles: an index plus a generation. A default-constructed handle is invalid; a
/// handle of a removed object is detected as stale (its slot's generation moved on), never
/// dereferenced. One template for every kind of id; the tag only keeps the kinds apart.

#include <cstdint>

namespace chimera {

template <class Tag>
struct Handle {
  std::uint32_t index = ~0u;
  std::uint32_t generation = 0;
  /// False for a default-constructed handle (says nothing about staleness: ask the world).
  bool isSet() const { return index != ~0u; }
  friend bool operator==(const Handle&, const Handle&) = default;
};

}  // namespace chimera
