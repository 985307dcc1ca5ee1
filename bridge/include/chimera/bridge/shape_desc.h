#pragma once
/// Neutral collision-shape descriptions, in the body frame (origin at the centre of mass, as in
/// Bullet, where a shape's origin is the body's centre of mass).

#include <chimera/pbd/types.h>

#include <array>
#include <cstdint>
#include <vector>

namespace chimera::bridge {

/// The shape families the bridge understands (Bullet's btBoxShape, btSphereShape,
/// btCapsuleShape, btCylinderShape, btConeShape, btConvexHullShape, btCompoundShape and
/// triangle meshes).
enum class ShapeType : std::uint8_t {
  Box,
  Sphere,
  Capsule,
  Cylinder,
  Cone,
  ConvexHull,
  Compound,
  TriangleMesh
};

struct ShapeChild;

/// A shape. Only the fields of its `type` are read. Dimensions in metres.
///
/// Margins follow Bullet: for Box and Cylinder the given dimensions are the outer size (Bullet
/// keeps the margin inside them); Sphere and Capsule are all margin (field ignored); Cone and
/// ConvexHull are the core geometry and Bullet's collision surface lies `margin` further out.
/// Sampling fills the core geometry; localBounds() reports the collision surface.
struct ShapeDesc {
  ShapeType type = ShapeType::Box;
  pbd::Vec3 halfExtents = pbd::Vec3::Constant(0.5f);  ///< Box: half sizes, each > 0.
  float radius = 0.5f;      ///< Sphere, Capsule, Cylinder, Cone (base radius), > 0.
  float halfHeight = 0.5f;  ///< Capsule: half segment length (>= 0); Cylinder, Cone: half height.
  int axis = 1;             ///< Capsule, Cylinder, Cone: 0, 1 or 2 (X, Y, Z); cone apex at +axis.
  float margin = 0.04f;     ///< Bullet collision margin, >= 0 (see above).
  std::vector<pbd::Vec3> points;  ///< ConvexHull points; TriangleMesh vertices.
  /// TriangleMesh: closed, consistently oriented (counter-clockwise seen from outside).
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<ShapeChild> children;  ///< Compound: convex children (no nested compounds).

  /// A box of half extents `half`.
  static ShapeDesc box(const pbd::Vec3& half);
  /// A sphere of radius `r`.
  static ShapeDesc sphere(float r);
  /// A capsule: segment of half length `halfHeight` along `axis`, inflated by `r`.
  static ShapeDesc capsule(float r, float halfHeight, int axis = 1);
  /// A solid cylinder of radius `r` and half height `halfHeight` along `axis`.
  static ShapeDesc cylinder(float r, float halfHeight, int axis = 1);
  /// A cone of base radius `r`, centred on its half height, apex at +halfHeight along `axis`.
  static ShapeDesc cone(float r, float halfHeight, int axis = 1);
  /// The convex hull of `points` (at least 4, not coplanar), inflated by `margin`.
  static ShapeDesc convexHull(std::vector<pbd::Vec3> points, float margin = 0.04f);
  /// A union of convex children placed by their poses.
  static ShapeDesc compound(std::vector<ShapeChild> children);
  /// A closed triangle mesh.
  static ShapeDesc triangleMesh(std::vector<pbd::Vec3> vertices,
                                std::vector<std::array<std::uint32_t, 3>> triangles);
};

/// A child of a compound: a convex shape placed in the compound's frame.
struct ShapeChild {
  pbd::Pose pose;
  ShapeDesc shape;
};

/// A compound child's pose in the world, given the compound's pose.
inline pbd::Pose childPose(const pbd::Pose& compound, const ShapeChild& c) {
  return {compound.position + compound.orientation * c.pose.position,
          compound.orientation * c.pose.orientation};
}
/// A point of a compound child's frame in the compound's frame.
inline pbd::Vec3 childToCompound(const ShapeChild& c, const pbd::Vec3& p) {
  return c.pose.position + c.pose.orientation * p;
}
/// A point of the compound's frame in a child's frame, in double precision.
inline Eigen::Vector3d compoundToChild(const ShapeChild& c, const Eigen::Vector3d& p) {
  return c.pose.orientation.cast<double>().conjugate() * (p - c.pose.position.cast<double>());
}

/// Throws chimera::Error naming the field and its value unless `s` is well formed: finite,
/// positive dimensions, axis in {0,1,2}, hull with 4+ non-coplanar points, compound with 1+
/// convex children, mesh with valid indices and a positive enclosed volume.
void validate(const ShapeDesc& s);

/// Bounds of the collision surface in the shape's frame (margins included where Bullet puts
/// them outside the core geometry).
pbd::Aabb localBounds(const ShapeDesc& s);

/// Bounds of the core geometry, the region sampling fills.
pbd::Aabb coreBounds(const ShapeDesc& s);

/// Human-readable name of a shape type ("Box", "Sphere", ...).
const char* toString(ShapeType t);

}  // namespace chimera::bridge
