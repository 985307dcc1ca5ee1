#pragma once
/// Fracture: the connected components of a cluster's unbroken links become rigid fragments.

#include <chimera/bridge/conversion.h>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace chimera::bridge {

/// One fragment of a broken cluster.
struct Fragment {
  std::vector<std::uint32_t> particles;  ///< Indices into the parent's particles, ascending.
  /// Mass, centre of mass and momenta of exactly those particles; orientation = principal frame
  /// of their inertia (identity-aligned for a single particle).
  RigidState state;
  ShapeDesc shape;  ///< Convex hull of the particles (margin = particle radius); a sphere of
                    ///< the particle radius for a single particle.
  /// Template for turning the fragment back into particles (every link between its particles,
  /// broken ones inside it included, rest length = length at the split: a solid); null when the
  /// fragment is flat
  /// (fewer than 4 particles, or coplanar), whose inertia then includes each particle's solid
  /// sphere inertia 2/5 m r^2 so the rigid body is well posed.
  std::shared_ptr<const ClusterTemplate> cluster;
  ConversionReport report;  ///< Per fragment: momenta before (particles) and after (rigid).
  /// A piece under minFragmentParticles with ClusterSettings::smallFragments = Debris, or one
  /// with Merge that had no neighbour left to join: to be kept as free debris particles, never
  /// a rigid body (its state and shape are still filled).
  bool debris = false;
};

/// Splits a cluster along its broken links: union of the particles joined by unbroken links of
/// t.links (those whose index is not in `brokenLinks`), one fragment per component, ordered by
/// their smallest particle index. Pieces of fewer than t.settings.minFragmentParticles particles
/// are merged first: the smallest piece (ties: smallest first particle) joins the largest piece
/// it is still next to, through a broken link at most 1.5x its rest length now (ties: smallest
/// first particle; pieces that flew apart stay apart), the broken links between the two count as
/// unbroken again (the fragment's template keeps them, rest length = length at the split), and
/// so on until every piece is large enough or has no linked neighbour; a piece still under the
/// minimum then (it flew apart) comes back with Fragment::debris set when at least one piece
/// reaches the minimum (otherwise it is kept: a body is not turned to debris whole). With
/// t.settings.smallFragments = Debris nothing merges and every such piece comes back with
/// Fragment::debris set. Per fragment linear and
/// angular momentum are exact (so the total linear momentum is too, and the total angular momentum
/// about any point). Throws chimera::Error on size mismatch, non-finite input or a link index out
/// of range.
std::vector<Fragment> splitFragments(const ClusterTemplate& t, std::span<const pbd::Vec3> x,
                                     std::span<const pbd::Vec3> v,
                                     std::span<const std::uint32_t> brokenLinks);

}  // namespace chimera::bridge
