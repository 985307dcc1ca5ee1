#pragma once
// Uniform-grid spatial hash for particle-particle contact candidates (private to src/).
// Cells of one size are hashed into a power-of-two table, particles counting-sorted by bucket
// (stable, so the output order depends only on the input: deterministic). Each particle visits
// the 27 cells around its own and compares integer cell coordinates, so a pair is reported once
// even when two cells share a bucket. All storage is reused between builds: no allocation once
// the particle count has been seen.

#include <chimera/pbd/types.h>

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace chimera::pbd::detail {

struct CandidatePair {
  std::uint32_t a, b;  // a < b, global particle indices
};

class SpatialHash {
 public:
  /// Sorts `x` into cells of edge `cellSize` (> 0). Only particles with `active[i]` != 0 enter.
  void build(std::span<const Vec3> x, std::span<const std::uint8_t> active, float cellSize);

  /// Appends to `out` every pair (a < b) of active particles closer than
  /// radius[a] + radius[b] + margin for which accept(a, b) is true, with a in [aBegin, aEnd),
  /// ordered by a. Requires cellSize >= the largest such cutoff (the caller's job), or pairs
  /// are missed. Read-only: calls on disjoint ranges may run concurrently, and their outputs
  /// concatenated in range order are the output of one call over the union.
  template <class Accept>
  void findPairs(std::span<const Vec3> x, std::span<const float> radius, float margin,
                 std::uint32_t aBegin, std::uint32_t aEnd, Accept&& accept,
                 std::vector<CandidatePair>& out) const;

  /// Heap bytes of the hash's arrays (capacities).
  std::size_t memoryBytes() const;

 private:
  std::uint32_t bucketOf(int ix, int iy, int iz) const {
    const std::uint32_t h = static_cast<std::uint32_t>(ix) * 73856093u ^
                            static_cast<std::uint32_t>(iy) * 19349663u ^
                            static_cast<std::uint32_t>(iz) * 83492791u;
    return h & mask_;
  }

  float invCell_ = 1.0f;
  std::uint32_t mask_ = 0;
  std::vector<std::uint32_t> bucketStart_;  // size table + 1
  std::vector<std::uint32_t> sorted_;       // particle indices by bucket
  // Cell coordinates per particle; an inactive particle's are kInactive, which cellIndex never
  // returns (it clamps to +-2^30).
  std::vector<Eigen::Vector3i> cell_;
  static constexpr int kInactive = std::numeric_limits<int>::min();
};

template <class Accept>
void SpatialHash::findPairs(std::span<const Vec3> x, std::span<const float> radius, float margin,
                            std::uint32_t aBegin, std::uint32_t aEnd, Accept&& accept,
                            std::vector<CandidatePair>& out) const {
  for (std::uint32_t a = aBegin; a < aEnd; ++a) {
    const Eigen::Vector3i ca = cell_[a];
    if (ca.x() == kInactive) continue;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const Eigen::Vector3i cb = ca + Eigen::Vector3i(dx, dy, dz);
          const std::uint32_t bucket = bucketOf(cb.x(), cb.y(), cb.z());
          for (std::uint32_t k = bucketStart_[bucket]; k < bucketStart_[bucket + 1]; ++k) {
            const std::uint32_t b = sorted_[k];
            if (b <= a || cell_[b] != cb) continue;
            const float cutoff = radius[a] + radius[b] + margin;
            if ((x[a] - x[b]).squaredNorm() >= cutoff * cutoff) continue;
            if (!accept(a, b)) continue;
            out.push_back({a, b});
          }
        }
  }
}

}  // namespace chimera::pbd::detail
