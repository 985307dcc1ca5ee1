// Signed distances of the static collider shapes.
#include <chimera/pbd/collider.h>

#include <cmath>

namespace chimera::pbd {

Collider Collider::plane(const Vec3& normal, float offset, const Material& m) {
  Collider c;
  c.type = ColliderType::Plane;
  c.normal = normal;
  c.offset = offset;
  c.material = m;
  return c;
}

Collider Collider::box(const Vec3& half, const Pose& pose, const Material& m) {
  Collider c;
  c.type = ColliderType::Box;
  c.halfExtents = half;
  c.pose = pose;
  c.material = m;
  return c;
}

Collider Collider::sphere(float r, const Vec3& centre, const Material& m) {
  Collider c;
  c.type = ColliderType::Sphere;
  c.radius = r;
  c.pose.position = centre;
  c.material = m;
  return c;
}

Collider Collider::capsule(float r, float halfHeight, const Pose& pose, const Material& m) {
  Collider c;
  c.type = ColliderType::Capsule;
  c.radius = r;
  c.halfHeight = halfHeight;
  c.pose = pose;
  c.material = m;
  return c;
}

SurfacePoint closestSurface(const Collider& c, const Vec3& p) {
  switch (c.type) {
    case ColliderType::Plane:
      return {c.normal.dot(p) - c.offset, c.normal};
    case ColliderType::Sphere: {
      const Vec3 d = p - c.pose.position;
      const float len = d.norm();
      // At the centre every direction is closest: +Y, deterministically.
      const Vec3 n = len > 0.0f ? Vec3(d / len) : Vec3::UnitY();
      return {len - c.radius, n};
    }
    case ColliderType::Box: {
      const Vec3 local = c.pose.orientation.conjugate() * (p - c.pose.position);
      const Vec3 q = local.cwiseAbs() - c.halfExtents;
      if ((q.array() > 0.0f).any()) {
        const Vec3 closest = local.cwiseMax(-c.halfExtents).cwiseMin(c.halfExtents);
        const Vec3 diff = local - closest;
        const float len = diff.norm();
        return {len, c.pose.orientation * Vec3(diff / len)};
      }
      // Inside: leave through the nearest face (first axis wins a tie, +side at zero).
      int axis = 0;
      if (q.y() > q[axis]) axis = 1;
      if (q.z() > q[axis]) axis = 2;
      Vec3 n = Vec3::Zero();
      n[axis] = local[axis] < 0.0f ? -1.0f : 1.0f;
      return {q[axis], c.pose.orientation * n};
    }
    case ColliderType::Capsule: {
      const Vec3 local = c.pose.orientation.conjugate() * (p - c.pose.position);
      const float t = std::clamp(local.y(), -c.halfHeight, c.halfHeight);
      const Vec3 d = local - Vec3(0.0f, t, 0.0f);
      const float len = d.norm();
      const Vec3 n = len > 0.0f ? Vec3(d / len) : Vec3::UnitX();
      return {len - c.radius, c.pose.orientation * n};
    }
  }
  return {std::numeric_limits<float>::infinity(), Vec3::UnitY()};
}

}  // namespace chimera::pbd
