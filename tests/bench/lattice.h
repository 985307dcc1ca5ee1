#pragma once
/// The lattice scene shared by the PBD and the Bullet lattice benchmarks: one description, so
/// both solvers see the same particles, the same links in the same order and the same pins.

#include <chimera/pbd/types.h>

#include <cstdint>
#include <span>
#include <vector>

namespace chimera::bench {

/// A link between two lattice particles (indices into Lattice::positions).
struct LatticeLink {
  std::uint32_t a = 0;
  std::uint32_t b = 0;
};

/// An R x R x R lattice of particles joined by structural links (the axis neighbours) and shear
/// links (both diagonals of every lattice face), pinned at the four top corners so it hangs.
struct Lattice {
  int resolution = 0;                 ///< R: particles per edge.
  float spacing = 0.0f;               ///< m between axis neighbours.
  std::vector<pbd::Vec3> positions;   ///< R^3 rest positions, x fastest, then y, then z.
  std::vector<LatticeLink> links;     ///< Structural and shear links, in sweep order.
  std::vector<std::uint32_t> pinned;  ///< Particles with infinite mass.
  std::uint32_t structuralLinks = 0;  ///< 3 R^2 (R - 1).
  std::uint32_t shearLinks = 0;       ///< 6 R (R - 1)^2.
};

/// Builds the lattice with its lowest corner at `origin`. Links are emitted particle by particle
/// (each particle's links to its +x/+y/+z neighbours and the diagonals of the faces it is the
/// lowest corner of): the natural order a user writes. Reordering (e.g. colouring) for speed or
/// convergence is each solver's own business; both get this same order.
Lattice makeLattice(int resolution, float spacing, const pbd::Vec3& origin);

/// Mean over all links of |length - rest| / rest at positions `x` (one per lattice particle):
/// reported by both lattice benchmarks so a run shows the two solvers simulated the same,
/// sane thing (a hanging lattice strains a few tenths of a percent; an unstable one, tens).
double meanStrain(const Lattice& lattice, std::span<const pbd::Vec3> x);

}  // namespace chimera::bench
