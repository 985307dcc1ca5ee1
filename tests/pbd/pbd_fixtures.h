#pragma once
// Small scene builders shared by the particle-solver tests.

#include <chimera/pbd/particle_world.h>

#include <cmath>
#include <numbers>

namespace chimera::pbd::test {

/// A cube of n^3 particles of `radius`, spaced 2 * radius, centred at `centre`, total `mass`,
/// held by one shape-matching cluster of the given stiffness. Velocities v + omega x r.
inline GroupDef cube(int n, float radius, const Vec3& centre, float mass = 1.0f,
                     float stiffness = 1.0f, const Vec3& v = Vec3::Zero(),
                     const Vec3& omega = Vec3::Zero()) {
  GroupDef def;
  const float spacing = 2.0f * radius;
  const float half = 0.5f * spacing * static_cast<float>(n - 1);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        ParticleDef p;
        const Vec3 r(i * spacing - half, j * spacing - half, k * spacing - half);
        p.position = centre + r;
        p.velocity = v + omega.cross(r);
        p.mass = mass / static_cast<float>(n * n * n);
        p.radius = radius;
        def.particles.push_back(p);
      }
  def.shapeMatches.push_back({{}, stiffness});
  return def;
}

/// An r^3 lattice of particles spaced `s` from `origin` (x fastest, then y, then z), joined by
/// hard links to the axis neighbours and across both diagonals of every lattice face, hanging
/// from its four top corners (pinned): 3 r^2 (r - 1) + 6 r (r - 1)^2 links.
inline GroupDef hangingLattice(int r, float s, const Vec3& origin) {
  GroupDef def;
  auto id = [r](int i, int j, int k) { return static_cast<std::uint32_t>(i + r * (j + r * k)); };
  for (int k = 0; k < r; ++k)
    for (int j = 0; j < r; ++j)
      for (int i = 0; i < r; ++i) {
        ParticleDef p;
        p.position = origin + s * Vec3(float(i), float(j), float(k));
        p.radius = 0.25f * s;
        p.pinned = j == r - 1 && (i == 0 || i == r - 1) && (k == 0 || k == r - 1);
        def.particles.push_back(p);
      }
  for (int k = 0; k < r; ++k)
    for (int j = 0; j < r; ++j)
      for (int i = 0; i < r; ++i) {
        const std::uint32_t a = id(i, j, k);
        if (i + 1 < r) def.distances.push_back({a, id(i + 1, j, k)});
        if (j + 1 < r) def.distances.push_back({a, id(i, j + 1, k)});
        if (k + 1 < r) def.distances.push_back({a, id(i, j, k + 1)});
        if (i + 1 < r && j + 1 < r) {
          def.distances.push_back({a, id(i + 1, j + 1, k)});
          def.distances.push_back({id(i + 1, j, k), id(i, j + 1, k)});
        }
        if (j + 1 < r && k + 1 < r) {
          def.distances.push_back({a, id(i, j + 1, k + 1)});
          def.distances.push_back({id(i, j + 1, k), id(i, j, k + 1)});
        }
        if (i + 1 < r && k + 1 < r) {
          def.distances.push_back({a, id(i + 1, j, k + 1)});
          def.distances.push_back({id(i + 1, j, k), id(i, j, k + 1)});
        }
      }
  return def;
}

/// Total linear momentum of every group.
inline Vec3 totalMomentum(const ParticleWorld& w) {
  Vec3 p = Vec3::Zero();
  for (GroupHandle g : w.groups()) p += w.linearMomentum(g);
  return p;
}

/// Complete elliptic integral of the first kind K(k), by the arithmetic-geometric mean.
inline double ellipticK(double k) {
  double a = 1.0, b = std::sqrt(1.0 - k * k);
  for (int i = 0; i < 30; ++i) {
    const double an = 0.5 * (a + b);
    b = std::sqrt(a * b);
    a = an;
  }
  return std::numbers::pi / (2.0 * a);
}

}  // namespace chimera::pbd::test
