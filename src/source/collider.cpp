// Signed distances of the collider shapes, each computed in the shape's local frame.
#include <chimera/pbd/collider.h>

#include <algorithm>
#include <cmath>

namespace chimera::pbd {

namespace {

Collider make(ColliderType type, const Pose& pose, const Material& m) {
  Collider c;
  c.type = type;
  c.pose = pose;
  c.material = m;
  return c;
}

// Unit vector from the axis toward (x, 0, z); +X on the axis itself (deterministic).
Vec3 radialDirection(const Vec3& local, float& rho) {
  rho = std::sqrt(local.x() * local.x() + local.z() * local.z());
  return rho > 0.0f ? Vec3(local.x() / rho, 0.0f, local.z() / rho) : Vec3::UnitX();
}

// Closest point on segment ab to q, in 2D.
Eigen::Vector2f closestOnSegment(const Eigen::Vector2f& q, const Eigen::Vector2f& a,
                                 const Eigen::Vector2f& b) {
  const Eigen::Vector2f ab = b - a;
  const float t = std::clamp((q - a).dot(ab) / ab.squaredNorm(), 0.0f, 1.0f);
  return a + t * ab;
}

SurfacePoint localSurface(const Collider& c, const Vec3& p, float maxDistance) {
  switch (c.type) {
    case ColliderType::Plane:
      return {c.normal.dot(p) - c.offset, c.normal};
    case ColliderType::Sphere: {
      const float len = p.norm();
      // At the centre every direction is closest: +Y, deterministically.
      return {len - c.radius, len > 0.0f ? Vec3(p / len) : Vec3::UnitY()};
    }
    case ColliderType::Box: {
      const Vec3 q = p.cwiseAbs() - c.halfExtents;
      if ((q.array() > 0.0f).any()) {
        const Vec3 diff = p - p.cwiseMax(-c.halfExtents).cwiseMin(c.halfExtents);
        const float len = diff.norm();
        return {len, diff / len};
      }
      // Inside: leave through the nearest face (first axis wins a tie, +side at zero).
      int axis = 0;
      if (q.y() > q[axis]) axis = 1;
      if (q.z() > q[axis]) axis = 2;
      Vec3 n = Vec3::Zero();
      n[axis] = p[axis] < 0.0f ? -1.0f : 1.0f;
      return {q[axis], n};
    }
    case ColliderType::Capsule: {
      const float t = std::clamp(p.y(), -c.halfHeight, c.halfHeight);
      const Vec3 d = p - Vec3(0.0f, t, 0.0f);
      const float len = d.norm();
      return {len - c.radius, len > 0.0f ? Vec3(d / len) : Vec3::UnitX()};
    }
    case ColliderType::Cylinder: {
      float rho;
      const Vec3 radial = radialDirection(p, rho);
      const float dr = rho - c.radius, da = std::fabs(p.y()) - c.halfHeight;
      const Vec3 axial = p.y() < 0.0f ? Vec3(-Vec3::UnitY()) : Vec3(Vec3::UnitY());
      if (dr > 0.0f && da > 0.0f) {
        const float len = std::sqrt(dr * dr + da * da);
        return {len, (dr * radial + da * axial) / len};
      }
      if (dr >= da) return {dr, radial};
      return {da, axial};
    }
    case ColliderType::Cone: {
      // In the half-plane (rho, y): the triangle (0, -h), (r, -h), (0, h); its two surface
      // edges are the base and the slant (the axis is inside, not a surface).
      float rho;
      const Vec3 radial = radialDirection(p, rho);
      const Eigen::Vector2f q(rho, p.y());
      const Eigen::Vector2f base0(0.0f, -c.halfHeight), rim(c.radius, -c.halfHeight),
          apex(0.0f, c.halfHeight);
      const Eigen::Vector2f onBase = closestOnSegment(q, base0, rim);
      const Eigen::Vector2f onSlant = closestOnSegment(q, rim, apex);
      const float dBase = (q - onBase).norm(), dSlant = (q - onSlant).norm();
      // Inside: above the base and below the slant line.
      const Eigen::Vector2f slantNormal =
          Eigen::Vector2f(2.0f * c.halfHeight, c.radius).normalized();  // outward
      const bool inside = q.y() > -c.halfHeight && (q - rim).dot(slantNormal) < 0.0f;
      Eigen::Vector2f n2;
      float dist;
      if (inside) {
        if (dBase <= dSlant) {
          n2 = Eigen::Vector2f(0.0f, -1.0f);
          dist = -dBase;
        } else {
          n2 = slantNormal;
          dist = -dSlant;
        }
      } else {
        const Eigen::Vector2f closest = dBase <= dSlant ? onBase : onSlant;
        dist = std::min(dBase, dSlant);
        n2 = dist > 0.0f ? Eigen::Vector2f((q - closest) / dist) : slantNormal;
      }
      return {dist, n2.x() * radial + n2.y() * Vec3::UnitY()};
    }
    case ColliderType::TriangleMesh: {
      const TriangleMeshShape::Hit hit = c.mesh->closest(p, maxDistance);
      return {hit.distance, hit.normal};
    }
    case ColliderType::ConvexHull: {
      float best = -std::numeric_limits<float>::infinity();
      Vec3 n = Vec3::UnitY();
      for (const Eigen::Vector4f& plane : c.planes) {
        const float d = plane.head<3>().dot(p) - plane.w();
        if (d > best) {
          best = d;
          n = plane.head<3>();
        }
      }
      return {best, n};
    }
  }
  return {std::numeric_limits<float>::infinity(), Vec3::UnitY()};
}

// A capsule, cylinder or cone: a radius and a half height.
Collider makeRound(ColliderType type, float r, float halfHeight, const Pose& pose,
                   const Material& m) {
  Collider c = make(type, pose, m);
  c.radius = r;
  c.halfHeight = halfHeight;
  return c;
}

}  // namespace

Collider Collider::plane(const Vec3& normal, float offset, const Material& m) {
  Collider c = make(ColliderType::Plane, Pose{}, m);
  c.normal = normal;
  c.offset = offset;
  return c;
}

Collider Collider::box(const Vec3& half, const Pose& pose, const Material& m) {
  Collider c = make(ColliderType::Box, pose, m);
  c.halfExtents = half;
  return c;
}

Collider Collider::sphere(float r, const Vec3& centre, const Material& m) {
  Collider c = make(ColliderType::Sphere, Pose{centre, Quat::Identity()}, m);
  c.radius = r;
  return c;
}

Collider Collider::capsule(float r, float halfHeight, const Pose& pose, const Material& m) {
  return makeRound(ColliderType::Capsule, r, halfHeight, pose, m);
}

Collider Collider::cylinder(float r, float halfHeight, const Pose& pose, const Material& m) {
  return makeRound(ColliderType::Cylinder, r, halfHeight, pose, m);
}

Collider Collider::cone(float r, float halfHeight, const Pose& pose, const Material& m) {
  return makeRound(ColliderType::Cone, r, halfHeight, pose, m);
}

Collider Collider::triangleMesh(std::shared_ptr<const TriangleMeshShape> mesh, const Pose& pose,
                                const Material& m) {
  Collider c = make(ColliderType::TriangleMesh, pose, m);
  c.mesh = std::move(mesh);
  return c;
}

Collider Collider::convexHull(std::vector<Eigen::Vector4f> planes, const Pose& pose,
                              const Material& m) {
  Collider c = make(ColliderType::ConvexHull, pose, m);
  c.planes = std::move(planes);
  return c;
}

SurfacePoint closestSurface(const Collider& c, const Pose& pose, const Vec3& p, float maxDistance) {
  if (c.type == ColliderType::Sphere) {
    // A sphere's distance and normal do not depend on its orientation: no rotation to its frame
    // and back (a compound proxy of particle spheres, a fragment's, asks this per particle per
    // pre-stabilisation sweep: two of the three quaternion products per call).
    const Vec3 d = p - pose.position;
    const float len = d.norm();
    return {len - c.radius, len > 0.0f ? Vec3(d / len) : Vec3(pose.orientation * Vec3::UnitY())};
  }
  const Vec3 local = pose.orientation.conjugate() * (p - pose.position);
  const SurfacePoint s = localSurface(c, local, maxDistance);
  return {s.distance, pose.orientation * s.normal};
}

SurfacePoint closestSurface(const Collider& c, const Pose& pose, const Vec3& p) {
  return closestSurface(c, pose, p, std::numeric_limits<float>::infinity());
}

SurfacePoint closestSurface(const Collider& c, const Vec3& p) {
  return closestSurface(c, c.pose, p);
}

}  // namespace chimera::pbd
