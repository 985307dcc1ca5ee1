#include "lattice.h"

#include <cmath>

namespace chimera::bench {

Lattice makeLattice(int resolution, float spacing, const pbd::Vec3& origin) {
  Lattice lattice;
  lattice.resolution = resolution;
  lattice.spacing = spacing;
  const int r = resolution;
  const auto index = [r](int i, int j, int k) {
    return static_cast<std::uint32_t>(i + r * (j + r * k));
  };
  lattice.positions.reserve(static_cast<std::size_t>(r) * r * r);
  for (int k = 0; k < r; ++k) {
    for (int j = 0; j < r; ++j) {
      for (int i = 0; i < r; ++i) {
        lattice.positions.push_back(origin + spacing * pbd::Vec3(static_cast<float>(i),
                                                                 static_cast<float>(j),
                                                                 static_cast<float>(k)));
      }
    }
  }
  const std::size_t structural = 3u * r * r * (r - 1);
  const std::size_t shear = 6u * r * (r - 1) * (r - 1);
  lattice.links.reserve(structural + shear);
  const auto link = [&lattice](std::uint32_t a, std::uint32_t b) {
    lattice.links.push_back({a, b});
  };
  for (int k = 0; k < r; ++k) {
    for (int j = 0; j < r; ++j) {
      for (int i = 0; i < r; ++i) {
        const std::uint32_t p = index(i, j, k);
        const bool xi = i + 1 < r;
        const bool yj = j + 1 < r;
        const bool zk = k + 1 < r;
        // Structural: the axis neighbours.
        if (xi) link(p, index(i + 1, j, k));
        if (yj) link(p, index(i, j + 1, k));
        if (zk) link(p, index(i, j, k + 1));
        // Shear: both diagonals of each face whose lowest corner is p.
        if (xi && yj) {
          link(p, index(i + 1, j + 1, k));
          link(index(i + 1, j, k), index(i, j + 1, k));
        }
        if (xi && zk) {
          link(p, index(i + 1, j, k + 1));
          link(index(i + 1, j, k), index(i, j, k + 1));
        }
        if (yj && zk) {
          link(p, index(i, j + 1, k + 1));
          link(index(i, j + 1, k), index(i, j, k + 1));
        }
      }
    }
  }
  lattice.structuralLinks = static_cast<std::uint32_t>(structural);
  lattice.shearLinks = static_cast<std::uint32_t>(lattice.links.size() - structural);
  const int top = r - 1;
  lattice.pinned = {index(0, top, 0), index(top, top, 0), index(0, top, top), index(top, top, top)};
  return lattice;
}

double meanStrain(const Lattice& lattice, std::span<const pbd::Vec3> x) {
  double sum = 0.0;
  for (const LatticeLink& l : lattice.links) {
    const float rest = (lattice.positions[l.a] - lattice.positions[l.b]).norm();
    sum += std::fabs((x[l.a] - x[l.b]).norm() - rest) / rest;
  }
  return lattice.links.empty() ? 0.0 : sum / static_cast<double>(lattice.links.size());
}

}  // namespace chimera::bench
