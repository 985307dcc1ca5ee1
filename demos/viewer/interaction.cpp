#include "interaction.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace chimera::viewer {
namespace {

struct Basis {
  Vec3 forward, side, up;
  float tanHalfFov;
};

Basis basis(const scenes::CameraDesc& c) {
  Basis b;
  b.forward = (c.target - c.eye).normalized();
  b.side = b.forward.cross(Vec3::UnitY()).normalized();
  b.up = b.side.cross(b.forward);
  b.tanHalfFov = std::tan(0.5f * c.fovDegrees * std::numbers::pi_v<float> / 180.0f);
  return b;
}

}  // namespace

Ray pixelRay(const scenes::CameraDesc& c, int w, int h, double px, double py) {
  const Basis b = basis(c);
  const float nx = float(2.0 * px / w - 1.0), ny = float(2.0 * py / h - 1.0);
  Ray r;
  r.origin = c.eye;
  r.direction =
      (b.forward + b.side * (nx * b.tanHalfFov * float(w) / float(h)) + b.up * (ny * b.tanHalfFov))
          .normalized();
  return r;
}

BodyId pickBody(const HybridWorld& w, const Ray& r) {
  QueryFilter bodiesOnly;
  bodiesOnly.statics = false;
  const auto hit = w.rayCast(r.origin, kPickDistance * r.direction, bodiesOnly);
  return hit ? hit->target.body : BodyId{};
}

Vec3 viewPlaneDrag(const scenes::CameraDesc& c, int h, double dx, double dy, const Vec3& anchor) {
  const Basis b = basis(c);
  const float depth = std::max((anchor - c.eye).dot(b.forward), 0.05f);
  const float metresPerPixel = 2.0f * depth * b.tanHalfFov / float(std::max(h, 1));
  return (b.side * float(dx) - b.up * float(dy)) * metresPerPixel;
}

Vec3 throwBody(HybridWorld& w, BodyId id, const Vec3& drag, float gain) {
  const Vec3 impulse = w.mass(id) * gain * drag;
  w.applyImpulse(id, impulse, w.centerOfMass(id));
  return impulse;
}

}  // namespace chimera::viewer
