#pragma once
/// Collision shapes of the particle world (neutral, no Bullet): plane, box, sphere, capsule,
/// cylinder, cone and convex hull, each with a pose and a friction/restitution material. They
/// serve as static colliders and as the shapes of rigid proxies (dynamic bodies, see
/// particle_world.h).

#include <chimera/pbd/types.h>

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace chimera::pbd {

/// An immutable triangle mesh with a bounding-volume hierarchy, shared by the colliders that use
/// it (static geometry: terrain, level meshes). Each triangle's outward side is given by its
/// winding (counter-clockwise seen from outside). Distances are signed by the nearest
/// triangle's side, so a particle that passes through a thin or open mesh is pushed back to
/// the side it came from only while it is within its radius of the surface.
class TriangleMeshShape {
 public:
  /// Builds the mesh; throws chimera::Error on non-finite vertices, out-of-range indices,
  /// degenerate (zero-area) triangles or an empty mesh.
  static std::shared_ptr<const TriangleMeshShape> create(
      std::vector<Vec3> vertices, std::vector<std::array<std::uint32_t, 3>> triangles);

  /// Closest surface point within `maxDistance` of `p` (local frame); distance +infinity when
  /// no triangle is that close.
  struct Hit {
    float distance;  ///< Signed: negative behind the nearest triangle.
    Vec3 normal;     ///< Unit, from the surface toward p (or the face normal at contact).
  };
  Hit closest(const Vec3& p, float maxDistance) const;

  std::span<const Vec3> vertices() const { return vertices_; }
  std::span<const std::array<std::uint32_t, 3>> triangles() const { return triangles_; }
  /// Bounds of the vertices.
  Aabb bounds() const;

 private:
  struct Node {
    Aabb box;
    std::uint32_t first, count;  // leaf: triangle range in order_; inner: count = 0
    std::uint32_t left, right;
  };
  TriangleMeshShape() = default;
  std::vector<Vec3> vertices_;
  std::vector<std::array<std::uint32_t, 3>> triangles_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

/// Surface material. Friction coefficients are dimensionless, >= 0; restitution in [0, 1].
/// Where two materials meet, Chimera combines friction by the geometric mean and restitution
/// by the maximum (Bullet's convention for friction; PhysX's "max" for restitution).
struct Material {
  float staticFriction = 0.5f;   ///< mu_s: a contact sticks while |dx_t| < mu_s * depth.
  float kineticFriction = 0.4f;  ///< mu_k: sliding contacts lose mu_k * depth of tangential motion.
  float restitution = 0.0f;      ///< e: normal speed after a bounce is e times the speed before.
};

enum class ColliderType : std::uint8_t {
  Plane,
  Box,
  Sphere,
  Capsule,
  Cylinder,
  Cone,
  ConvexHull,
  TriangleMesh
};

/// A static shape particles collide with. Dimensions in metres.
/// - Plane: the half-space below `normal . x = offset` is solid (in the frame of `pose`,
///   identity by default).
/// - Box: half extents along the local axes, placed by `pose`.
/// - Sphere: `radius` about `pose.position`.
/// - Capsule: segment of half length `halfHeight` along the local Y axis, inflated by `radius`.
/// - Cylinder: radius `radius`, half length `halfHeight` along local Y.
/// - Cone: base radius `radius` at local y = -halfHeight, apex at y = +halfHeight.
/// - TriangleMesh: `mesh` placed by `pose` (see TriangleMeshShape).
/// - ConvexHull: the intersection of the half-spaces `planes` (local frame; xyz: outward unit
///   normal, w: offset, inside where n . x <= w). Distance outside is the largest plane
///   distance, exact over faces and an underestimate near edges and corners (contacts start a
///   little early there, never late).
struct Collider {
  ColliderType type = ColliderType::Plane;
  Pose pose;
  Vec3 normal = Vec3::UnitY();  ///< Plane only: unit outward normal (normalised on add).
  float offset = 0.0f;          ///< Plane only: normal . x = offset on the surface.
  Vec3 halfExtents = Vec3::Constant(0.5f);        ///< Box only, each > 0.
  float radius = 0.5f;                            ///< Sphere and capsule, > 0.
  float halfHeight = 0.5f;                        ///< Capsule (>= 0), cylinder and cone (> 0).
  std::vector<Eigen::Vector4f> planes;            ///< ConvexHull only: at least 4, bounded.
  std::shared_ptr<const TriangleMeshShape> mesh;  ///< TriangleMesh only.
  Material material;
  /// Which groups it collides with (as a static collider; a proxy's shapes use the proxy's).
  CollisionFilter filter;
  /// A sensor (as a static collider; a proxy's shapes use RigidProxyDef::sensor): particles
  /// overlapping it are reported in StepReport::contacts (ContactSummary::sensor) and get no
  /// contact response.
  bool sensor = false;

  /// A ground plane through `offset * normal`.
  static Collider plane(const Vec3& normal, float offset, const Material& m = {});
  /// A box of half extents `half` placed at `pose`.
  static Collider box(const Vec3& half, const Pose& pose, const Material& m = {});
  /// A sphere of radius `r` centred at `centre`.
  static Collider sphere(float r, const Vec3& centre, const Material& m = {});
  /// A capsule of radius `r` and segment half length `halfHeight` along local Y.
  static Collider capsule(float r, float halfHeight, const Pose& pose, const Material& m = {});
  /// A cylinder of radius `r` and half length `halfHeight` along local Y.
  static Collider cylinder(float r, float halfHeight, const Pose& pose, const Material& m = {});
  /// A cone of base radius `r` (at y = -halfHeight) and apex at y = +halfHeight.
  static Collider cone(float r, float halfHeight, const Pose& pose, const Material& m = {});
  /// A triangle mesh placed at `pose`.
  static Collider triangleMesh(std::shared_ptr<const TriangleMeshShape> mesh, const Pose& pose,
                               const Material& m = {});
  /// A convex hull given by its face planes (see above).
  static Collider convexHull(std::vector<Eigen::Vector4f> planes, const Pose& pose,
                             const Material& m = {});
};

/// Signed distance from `p` to the collider surface (negative inside) and the outward unit
/// normal at the closest surface point. Deterministic fallback normals on medial points.
struct SurfacePoint {
  float distance;
  Vec3 normal;
};
SurfacePoint closestSurface(const Collider& c, const Vec3& p);
/// The same with the collider placed at `pose` instead of its own (a shape of a moving body).
SurfacePoint closestSurface(const Collider& c, const Pose& pose, const Vec3& p);
/// As closestSurface, but a triangle mesh only looks `maxDistance` far (beyond, the distance
/// is +infinity); the other shapes ignore the limit.
SurfacePoint closestSurface(const Collider& c, const Pose& pose, const Vec3& p, float maxDistance);

}  // namespace chimera::pbd
