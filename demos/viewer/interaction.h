#pragma once
/// What the viewer's mouse does, out of the GUI code so tests can call it: the ray through a
/// pixel, picking the body it hits, a drag in the view plane, and throwing a body.

#include "scene.h"

namespace chimera::viewer {

/// Velocity change per metre of drag in the view plane, 1/s.
inline constexpr float kThrowGain = 5.0f;

struct Ray {
  Vec3 origin = Vec3::Zero();
  Vec3 direction = Vec3::UnitZ();  ///< Unit.
};

/// The ray from the camera through pixel (px, py) of a viewport of w x h pixels (px, py from
/// the viewport's bottom left, GL convention).
Ray pixelRay(const scenes::CameraDesc& c, int w, int h, double px, double py);

/// How far a pick ray reaches, m.
inline constexpr float kPickDistance = 1000.0f;

/// The body the ray hits first within kPickDistance (HybridWorld::rayCast: its shape when
/// rigid, its particle spheres when particles; static geometry is looked through), or unset.
BodyId pickBody(const HybridWorld& w, const Ray& r);

/// The world displacement, in the view plane through `anchor`, of a mouse drag of (dx, dy)
/// pixels (screen convention: dy grows downwards) in a viewport `h` pixels high, m.
Vec3 viewPlaneDrag(const scenes::CameraDesc& c, int h, double dx, double dy, const Vec3& anchor);

/// Throws body `id`: an impulse mass * gain * drag at its centre of mass through
/// HybridWorld::applyImpulse (both representations), so its linear velocity changes by
/// gain * drag and its angular velocity not at all. Returns the impulse, N s. Throws on a stale
/// id or non-finite values.
Vec3 throwBody(HybridWorld& w, BodyId id, const Vec3& drag, float gain = kThrowGain);

}  // namespace chimera::viewer
