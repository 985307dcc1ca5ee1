// Shape factories, validation and bounds.
#include <chimera/bridge/shape_desc.h>

#include "mass_moments.h"

#include <algorithm>
#include <array>

namespace chimera::bridge {

using detail::fail;
using detail::str;

ShapeDesc ShapeDesc::box(const Vec3& half) {
  ShapeDesc s;
  s.type = ShapeType::Box;
  s.halfExtents = half;
  return s;
}
ShapeDesc ShapeDesc::sphere(float r) {
  ShapeDesc s;
  s.type = ShapeType::Sphere;
  s.radius = r;
  return s;
}
ShapeDesc ShapeDesc::capsule(float r, float halfHeight, int axis) {
  ShapeDesc s;
  s.type = ShapeType::Capsule;
  s.radius = r;
  s.halfHeight = halfHeight;
  s.axis = axis;
  return s;
}
ShapeDesc ShapeDesc::cylinder(float r, float halfHeight, int axis) {
  ShapeDesc s = capsule(r, halfHeight, axis);
  s.type = ShapeType::Cylinder;
  return s;
}
ShapeDesc ShapeDesc::cone(float r, float halfHeight, int axis) {
  ShapeDesc s = capsule(r, halfHeight, axis);
  s.type = ShapeType::Cone;
  return s;
}
ShapeDesc ShapeDesc::convexHull(std::vector<Vec3> points, float margin) {
  ShapeDesc s;
  s.type = ShapeType::ConvexHull;
  s.points = std::move(points);
  s.margin = margin;
  return s;
}
ShapeDesc ShapeDesc::compound(std::vector<ShapeChild> children) {
  ShapeDesc s;
  s.type = ShapeType::Compound;
  s.children = std::move(children);
  s.margin = 0.0f;  // Bullet's btCompoundShape default
  return s;
}
ShapeDesc ShapeDesc::triangleMesh(std::vector<Vec3> vertices,
                                  std::vector<std::array<std::uint32_t, 3>> triangles) {
  ShapeDesc s;
  s.type = ShapeType::TriangleMesh;
  s.points = std::move(vertices);
  s.triangles = std::move(triangles);
  return s;
}

const char* toString(ShapeType t) {
  // In ShapeType's order.
  constexpr std::array<const char*, 8> kNames = {"Box",  "Sphere",     "Capsule",  "Cylinder",
                                                 "Cone", "ConvexHull", "Compound", "TriangleMesh"};
  static_assert(kNames.size() == std::size_t(ShapeType::TriangleMesh) + 1);
  const auto i = std::size_t(t);
  return i < kNames.size() ? kNames[i] : "Unknown";
}

namespace {

void positive(const char* field, float v, const ShapeDesc& s) {
  if (!(std::isfinite(v) && v > 0.0f))
    fail("ShapeDesc(", toString(s.type), ").", field, " must be finite and > 0, got ", v);
}

void validateAt(const ShapeDesc& s, int depth) {
  if (!(std::isfinite(s.margin) && s.margin >= 0.0f))
    fail("ShapeDesc(", toString(s.type), ").margin must be finite and >= 0, got ", s.margin);
  switch (s.type) {
    case ShapeType::Box:
      for (int k = 0; k < 3; ++k)
        if (!(std::isfinite(s.halfExtents[k]) && s.halfExtents[k] > 0.0f))
          fail("ShapeDesc(Box).halfExtents[", k, "] must be finite and > 0, got ",
               s.halfExtents[k]);
      return;
    case ShapeType::Sphere:
      positive("radius", s.radius, s);
      return;
    case ShapeType::Capsule:
    case ShapeType::Cylinder:
    case ShapeType::Cone:
      positive("radius", s.radius, s);
      if (s.type == ShapeType::Capsule) {
        if (!(std::isfinite(s.halfHeight) && s.halfHeight >= 0.0f))
          fail("ShapeDesc(Capsule).halfHeight must be finite and >= 0, got ", s.halfHeight);
      } else {
        positive("halfHeight", s.halfHeight, s);
      }
      if (s.axis < 0 || s.axis > 2)
        fail("ShapeDesc(", toString(s.type), ").axis must be 0, 1 or 2, got ", s.axis);
      return;
    case ShapeType::ConvexHull: {
      if (s.points.size() < 4)
        fail("ShapeDesc(ConvexHull).points needs at least 4 points, got ", s.points.size());
      Vec3d mean = Vec3d::Zero();
      for (std::size_t i = 0; i < s.points.size(); ++i) {
        if (!s.points[i].allFinite())
          fail("ShapeDesc(ConvexHull).points[", i, "] must be finite, got ", str(s.points[i]));
        mean += s.points[i].cast<double>();
      }
      mean /= double(s.points.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const Vec3& p : s.points) {
        const Vec3d d = p.cast<double>() - mean;
        cov += d * d.transpose();
      }
      const Vec3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvalues();
      if (!(ev[0] > 1e-10 * ev[2]))
        fail("ShapeDesc(ConvexHull).points are coplanar or collinear (smallest spread ",
             std::sqrt(std::max(ev[0], 0.0)), " m): a hull needs volume");
      return;
    }
    case ShapeType::Compound:
      if (depth > 0) fail("ShapeDesc(Compound).children must not be compounds");
      if (s.children.empty()) fail("ShapeDesc(Compound).children must not be empty");
      for (std::size_t i = 0; i < s.children.size(); ++i) {
        const ShapeChild& c = s.children[i];
        if (!c.pose.position.allFinite() || !c.pose.orientation.coeffs().allFinite() ||
            std::fabs(c.pose.orientation.norm() - 1.0f) > 1e-3f)
          fail("ShapeDesc(Compound).children[", i, "].pose must be finite with a unit quaternion");
        if (c.shape.type == ShapeType::TriangleMesh)
          fail("ShapeDesc(Compound).children[", i, "] must be convex, got TriangleMesh");
        validateAt(c.shape, depth + 1);
      }
      return;
    case ShapeType::TriangleMesh: {
      if (s.points.size() < 4 || s.triangles.size() < 4)
        fail("ShapeDesc(TriangleMesh) needs at least 4 vertices and 4 triangles, got ",
             s.points.size(), " and ", s.triangles.size());
      for (std::size_t i = 0; i < s.points.size(); ++i)
        if (!s.points[i].allFinite())
          fail("ShapeDesc(TriangleMesh).points[", i, "] must be finite, got ", str(s.points[i]));
      double volume = 0;
      for (std::size_t t = 0; t < s.triangles.size(); ++t) {
        for (int k = 0; k < 3; ++k)
          if (s.triangles[t][k] >= s.points.size())
            fail("ShapeDesc(TriangleMesh).triangles[", t, "][", k, "] = ", s.triangles[t][k],
                 " is out of range (", s.points.size(), " vertices)");
        const Vec3d a = s.points[s.triangles[t][0]].cast<double>();
        const Vec3d b = s.points[s.triangles[t][1]].cast<double>();
        const Vec3d c = s.points[s.triangles[t][2]].cast<double>();
        volume += a.dot(b.cross(c)) / 6.0;
      }
      if (!(volume > 0.0))
        fail("ShapeDesc(TriangleMesh) encloses volume ", volume,
             " m^3: it must be closed and oriented counter-clockwise seen from outside");
      return;
    }
  }
  fail("ShapeDesc.type has an unknown value ", int(s.type));
}

pbd::Aabb boundsImpl(const ShapeDesc& s, bool withMargin) {
  pbd::Aabb b;
  auto grow = [&b](const Vec3& p) {
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  };
  switch (s.type) {
    case ShapeType::Box:
      grow(-s.halfExtents);
      grow(s.halfExtents);
      return b;
    case ShapeType::Sphere:
      grow(Vec3::Constant(-s.radius));
      grow(Vec3::Constant(s.radius));
      return b;
    case ShapeType::Capsule:
    case ShapeType::Cylinder:
    case ShapeType::Cone: {
      Vec3 h = Vec3::Constant(s.radius);
      h[s.axis] = s.halfHeight + (s.type == ShapeType::Capsule ? s.radius : 0.0f);
      if (s.type == ShapeType::Cone && withMargin) h += Vec3::Constant(s.margin);
      grow(-h);
      grow(h);
      return b;
    }
    case ShapeType::ConvexHull:
    case ShapeType::TriangleMesh:
      for (const Vec3& p : s.points) grow(p);
      if (s.type == ShapeType::ConvexHull && withMargin) {
        b.min -= Vec3::Constant(s.margin);
        b.max += Vec3::Constant(s.margin);
      }
      return b;
    case ShapeType::Compound:
      for (const ShapeChild& c : s.children) {
        const pbd::Aabb cb = boundsImpl(c.shape, withMargin);
        for (int corner = 0; corner < 8; ++corner) {
          const Vec3 p((corner & 1) ? cb.max.x() : cb.min.x(),
                       (corner & 2) ? cb.max.y() : cb.min.y(),
                       (corner & 4) ? cb.max.z() : cb.min.z());
          grow(childToCompound(c, p));
        }
      }
      return b;
  }
  return b;
}

}  // namespace

void validate(const ShapeDesc& s) {
  validateAt(s, 0);
}

pbd::Aabb localBounds(const ShapeDesc& s) {
  return boundsImpl(s, true);
}
pbd::Aabb coreBounds(const ShapeDesc& s) {
  return boundsImpl(s, false);
}

}  // namespace chimera::bridge
