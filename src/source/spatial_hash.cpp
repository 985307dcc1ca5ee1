#include "spatial_hash.h"

#include <bit>
#include <cmath>

namespace chimera::pbd::detail {

namespace {

// The cell of a coordinate in cell units: floor, clamped to +-2^30 so that the conversion to
// int is defined for any float (a particle 10^28 m away from a corrupted but well-formed input,
// NaN); every cell within the clamp is exact, as before.
int cellIndex(float s) {
  constexpr float kLimit = 1073741824.0f;  // 2^30
  if (!(s > -kLimit)) return -(1 << 30);
  if (!(s < kLimit)) return 1 << 30;
  return static_cast<int>(std::floor(s));
}

}  // namespace

void SpatialHash::build(std::span<const Vec3> x, std::span<const std::uint8_t> active,
                        float cellSize) {
  const std::size_t n = x.size();
  invCell_ = 1.0f / cellSize;
  // About two buckets per particle keeps chains short.
  const std::uint32_t table =
      std::bit_ceil(static_cast<std::uint32_t>(std::max<std::size_t>(2 * n, 16)));
  mask_ = table - 1;
  bucketStart_.assign(table + 1, 0);
  // Exactly the particles (resize would double; the count changes only with the groups).
  if (n > cell_.capacity()) cell_.reserve(n);
  if (n > sorted_.capacity()) sorted_.reserve(n);
  cell_.resize(n);
  sorted_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!active[i]) {
      cell_[i] = Eigen::Vector3i::Constant(kInactive);
      continue;
    }
    const Vec3 s = x[i] * invCell_;
    cell_[i] = Eigen::Vector3i(cellIndex(s.x()), cellIndex(s.y()), cellIndex(s.z()));
    ++bucketStart_[bucketOf(cell_[i].x(), cell_[i].y(), cell_[i].z())];
  }
  // Inclusive prefix sums: bucketStart_[b] is where bucket b ends (and [table], the total, where
  // the last one does).
  for (std::uint32_t b = 1; b <= table; ++b) bucketStart_[b] += bucketStart_[b - 1];
  // Stable counting sort without a cursor array: particles in descending index order, each put
  // just below its bucket's end, which walks each bucket's end down to its start. Every bucket
  // ends up holding its particles in ascending index order, [bucketStart_[b], bucketStart_[b+1]).
  // The bucket is hashed again from the cell rather than kept per particle (4 bytes each).
  for (std::size_t i = n; i-- > 0;) {
    const Eigen::Vector3i& c = cell_[i];
    if (c.x() == kInactive) continue;
    sorted_[--bucketStart_[bucketOf(c.x(), c.y(), c.z())]] = static_cast<std::uint32_t>(i);
  }
}

std::size_t SpatialHash::memoryBytes() const {
  return (bucketStart_.capacity() + sorted_.capacity()) * sizeof(std::uint32_t) +
         cell_.capacity() * sizeof(Eigen::Vector3i);
}

}  // namespace chimera::pbd::detail
