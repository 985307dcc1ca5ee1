#pragma once
/// Results and filters of HybridWorld's spatial queries (rayCast, rayCastAll, sphereCast,
/// shapeCast, overlap, overlapAabb). A query sees every body in whichever representation it is
/// in at that moment (Rigid: its Bullet shape; Particles: its particles' spheres) and every
/// piece of static geometry; ropes and quarantined rigid bodies are not reported. Design and
/// measured agreement between the representations: hybrid/README.md, "Spatial queries".

#include <chimera/hybrid/body.h>

#include <functional>

namespace chimera {

/// What a query found: a body or a piece of static geometry (exactly one of the two is set).
struct QueryTarget {
  BodyId body;              ///< The body (unset for static geometry).
  StaticId staticGeometry;  ///< The static geometry (unset for a body).
  /// The body's representation when the query ran (Rigid for static geometry).
  Representation representation = Representation::Rigid;
};

/// A hit of a ray or a swept shape.
struct QueryHit {
  QueryTarget target;
  /// World point of first contact, m: on the target's surface (Particles: on the surface of
  /// the particle sphere that was hit).
  Vec3 point = Vec3::Zero();
  /// Unit surface normal of the target at `point`, pointing out of the target (towards the
  /// ray's origin side).
  Vec3 normal = Vec3::Zero();
  /// Fraction of the translation travelled at the hit, in [0, 1]: the ray's point (or the
  /// swept shape's pose) at the hit is start + fraction * translation.
  float fraction = 1.0f;
};

/// Which targets a query considers.
struct QueryFilter {
  bool bodies = true;   ///< Report bodies.
  bool statics = true;  ///< Report static geometry.
  /// Layers considered: a target whose CollisionFilter::layer shares no bit with it is skipped.
  std::uint32_t mask = ~0u;
  /// Optional user test, called with each candidate before its geometry is tested; false skips
  /// it (the closest-hit queries then look behind it). Must not change the world.
  std::function<bool(const QueryTarget&)> accept;
};

}  // namespace chimera
