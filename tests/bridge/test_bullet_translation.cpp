// Bullet <-> neutral types: shapes, margins, inertia, body state.
#include "bridge_fixtures.h"

#include <BulletCollision/Gimpact/btGImpactShape.h>
#include <btBulletDynamicsCommon.h>

namespace chimera::bridge::test {
namespace {

// A dynamic Bullet body built the way Bullet users build them: inertia from the shape's
// calculateLocalInertia.
struct BulletBody {
  BulletShape shape;
  std::unique_ptr<btRigidBody> body;
  BulletBody(const ShapeDesc& desc, float mass) : shape(makeBulletShape(desc)) {
    btVector3 inertia;
    shape.get()->calculateLocalInertia(mass, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shape.get(), inertia);
    body = std::make_unique<btRigidBody>(info);
    btTransform t(btQuaternion(btVector3(1, 1, 0).normalized(), 0.6f), btVector3(0.5f, 2.0f, 1.0f));
    body->setCenterOfMassTransform(t);
    body->setLinearVelocity(btVector3(1.0f, -2.0f, 0.5f));
    body->setAngularVelocity(btVector3(0.3f, 2.0f, -1.0f));
  }
};

// The particle inertia of a body sampled from a Bullet body equals what the Bullet body really
// has (btRigidBody::getLocalInertia), <= 1e-5 relative (the bound), for every shape
// type, including Bullet's bounding-box approximations (capsule, cone, hull, compound).
TEST(BulletTranslation, ParticleInertiaEqualsBulletGetLocalInertia) {
  for (const auto& [name, desc] : everyShape()) {
    SCOPED_TRACE(name);
    BulletBody b(desc, 3.0f);
    const RigidState s = rigidStateFromBullet(*b.body);
    const ShapeDesc shape = shapeFromBullet(*b.body->getCollisionShape());
    const auto t = buildClusterTemplate(shape, s.massProperties(), settingsFor(0.04f));
    const btVector3 bi = b.body->getLocalInertia();
    const Eigen::Matrix3d want = Eigen::Vector3d(bi.x(), bi.y(), bi.z()).asDiagonal();
    EXPECT_LE(relErr(particleInertia(*t), want), 1e-5);
  }
}

// What Bullet 3.24 really computes, by hand: solid box and cylinder are exact; the capsule is
// the box bounding its spheres; cone and hull are the box of their AABB grown once more by the
// margin, and that AABB already carries the margin twice (getAabbSlow / the cached hull AABB
// add it to a support point that includes it), so 3 margins per side; a compound is the box of
// its children's AABBs. All 1e-6 relative (float arithmetic in Bullet). Measured on 3.24.
TEST(BulletTranslation, BulletInertiaIsWhatBulletComputes) {
  const float m = 2.0f;
  auto box = [m](Vec3 h) {
    const Vec3 l = 2 * h;
    return Vec3(m / 12 * (l.y() * l.y() + l.z() * l.z()), m / 12 * (l.x() * l.x() + l.z() * l.z()),
                m / 12 * (l.x() * l.x() + l.y() * l.y()));
  };
  auto near = [](const Vec3& a, const Vec3& b) { return (a - b).norm() <= 1e-6f * b.norm(); };
  EXPECT_TRUE(near(bulletLocalInertia(ShapeDesc::box(Vec3(0.5f, 0.3f, 0.2f)), m),
                   box(Vec3(0.5f, 0.3f, 0.2f))));
  EXPECT_TRUE(
      near(bulletLocalInertia(ShapeDesc::sphere(0.4f), m), Vec3::Constant(0.4f * m * 0.16f)));
  EXPECT_TRUE(
      near(bulletLocalInertia(ShapeDesc::capsule(0.2f, 0.3f), m), box(Vec3(0.2f, 0.5f, 0.2f))));
  const float r = 0.3f, hh = 0.25f;
  EXPECT_TRUE(near(
      bulletLocalInertia(ShapeDesc::cylinder(r, hh), m),
      Vec3(m * (4 * hh * hh / 12 + r * r / 4), m * r * r / 2, m * (4 * hh * hh / 12 + r * r / 4))));
  const float mg = 0.04f;
  EXPECT_TRUE(near(bulletLocalInertia(ShapeDesc::cone(0.3f, 0.4f), m),
                   box(Vec3(0.3f + 3 * mg, 0.4f + 3 * mg, 0.3f + 3 * mg))));
  const ShapeDesc hull = ShapeDesc::convexHull(
      {{-0.5f, -0.2f, -0.1f}, {0.5f, -0.2f, -0.1f}, {0, 0.2f, -0.1f}, {0, 0, 0.1f}}, mg);
  EXPECT_TRUE(
      near(bulletLocalInertia(hull, m), box(Vec3(0.5f + 3 * mg, 0.2f + 3 * mg, 0.1f + 3 * mg))));
  std::vector<ShapeChild> ch;
  ch.push_back({Pose{Vec3(0.5f, 0, 0), Quat::Identity()}, ShapeDesc::sphere(0.2f)});
  ch.push_back({Pose{Vec3(-0.5f, 0, 0), Quat::Identity()}, ShapeDesc::sphere(0.2f)});
  EXPECT_TRUE(near(bulletLocalInertia(ShapeDesc::compound(ch), m), box(Vec3(0.7f, 0.2f, 0.2f))));
}

// Neutral -> Bullet -> neutral keeps every dimension, axis, margin, child transform and mesh
// (exact: the values are copied, except margins Bullet clamps, none here).
TEST(BulletTranslation, ShapesRoundTripThroughBullet) {
  for (const auto& [name, desc] : everyShape()) {
    SCOPED_TRACE(name);
    const BulletShape b = makeBulletShape(desc);
    const ShapeDesc back = shapeFromBullet(*b.get());
    ASSERT_EQ(back.type, desc.type);
    const pbd::Aabb x = coreBounds(desc), y = coreBounds(back);
    EXPECT_LE((x.min - y.min).norm(), 1e-6f);
    EXPECT_LE((x.max - y.max).norm(), 1e-6f);
    if (desc.type == ShapeType::Capsule || desc.type == ShapeType::Cylinder ||
        desc.type == ShapeType::Cone) {
      EXPECT_EQ(back.axis, desc.axis);
      EXPECT_FLOAT_EQ(back.radius, desc.radius);
      EXPECT_FLOAT_EQ(back.halfHeight, desc.halfHeight);
    }
    if (desc.type == ShapeType::Cone || desc.type == ShapeType::ConvexHull) {
      EXPECT_FLOAT_EQ(back.margin, desc.margin);
    }
    if (desc.type == ShapeType::Compound) {
      ASSERT_EQ(back.children.size(), desc.children.size());
      for (std::size_t i = 0; i < desc.children.size(); ++i) {
        EXPECT_LE((back.children[i].pose.position - desc.children[i].pose.position).norm(), 1e-6f);
        EXPECT_LE(
            back.children[i].pose.orientation.angularDistance(desc.children[i].pose.orientation),
            1e-5f);
      }
    }
    if (desc.type == ShapeType::TriangleMesh) {
      EXPECT_EQ(back.points, desc.points);
      EXPECT_EQ(back.triangles, desc.triangles);
    }
  }
}

// The Bullet margin inside a box stays inside: a box's outer size is what was asked, whatever
// the margin; a hull's collision surface (its support points) is the points plus the margin
// (Bullet's own hull AABB is looser: points plus two margins).
TEST(BulletTranslation, MarginsAreAccountedFor) {
  ShapeDesc box = ShapeDesc::box(Vec3(0.5f, 0.5f, 0.5f));
  box.margin = 0.02f;
  const BulletShape b = makeBulletShape(box);
  btVector3 lo, hi;
  b.get()->getAabb(btTransform::getIdentity(), lo, hi);
  EXPECT_NEAR(hi.x(), 0.5f, 1e-6f);  // Bullet's box AABB is its outer size (margin inside)
  EXPECT_FLOAT_EQ(b.get()->getMargin(), 0.02f);
  const ShapeDesc hull = irregularHull();
  const BulletShape h = makeBulletShape(hull);
  const auto* convex = static_cast<const btConvexShape*>(h.get());
  const pbd::Aabb nb = localBounds(hull);
  EXPECT_NEAR(convex->localGetSupportingVertex(btVector3(1, 0, 0)).x(), nb.max.x(), 1e-5f);
  EXPECT_NEAR(convex->localGetSupportingVertex(btVector3(0, -1, 0)).y(), nb.min.y(), 1e-5f);
  h.get()->getAabb(btTransform::getIdentity(), lo, hi);
  EXPECT_NEAR(hi.x(), nb.max.x() + hull.margin, 1e-5f);
}

// applyRigidState then rigidStateFromBullet gives back the state (1e-6 relative: Bullet stores
// the inverse inertia, inverted back in float).
TEST(BulletTranslation, RigidStateRoundTripsThroughABtRigidBody) {
  BulletBody b(ShapeDesc::box(Vec3(0.4f, 0.2f, 0.1f)), 1.0f);
  RigidState s = movingBody(ShapeDesc::box(Vec3(0.4f, 0.2f, 0.1f)), 6.0f);
  applyRigidState(s, *b.body);
  const RigidState r = rigidStateFromBullet(*b.body);
  EXPECT_NEAR(r.mass, s.mass, 1e-6f * s.mass);
  EXPECT_LE((r.inertia - s.inertia).norm(), 1e-6f * s.inertia.norm());
  EXPECT_LE((r.position - s.position).norm(), 1e-6f);
  EXPECT_LE(r.orientation.angularDistance(s.orientation),
            1e-5f);  // Bullet stores a matrix; float rounding
  EXPECT_EQ(r.linearVelocity, s.linearVelocity);
  EXPECT_EQ(r.angularVelocity, s.angularVelocity);
}

// Bullet body -> cluster -> rigid -> Bullet body: the body ends where it started, within the
// issue's round-trip bounds.
TEST(BulletTranslation, BulletBodyRoundTripsThroughACluster) {
  BulletBody b(threePartCompound(), 4.0f);
  const RigidState s = rigidStateFromBullet(*b.body);
  const auto t = buildClusterTemplate(shapeFromBullet(*b.body->getCollisionShape()),
                                      s.massProperties(), settingsFor(0.04f));
  const Particles p = particlesOf(rigidToCluster(*t, s));
  FitOptions o;
  o.warmStart = s.orientation;
  applyRigidState(clusterToRigid(*t, p.x, p.v, o).state, *b.body);
  const RigidState r = rigidStateFromBullet(*b.body);
  EXPECT_LE((r.position - s.position).norm(), 1e-5f);
  EXPECT_LE(relErr(r.linearMomentum(), s.linearMomentum()), 1e-5);
  EXPECT_LE(relErr(r.angularMomentum(), s.angularMomentum()), 1e-4);
  EXPECT_LE(r.orientation.angularDistance(s.orientation), 1e-4f);
}

// A static body (zero inverse mass) has no cluster: a clear error.
TEST(BulletTranslation, StaticBodyIsRejected) {
  const BulletShape shape = makeBulletShape(ShapeDesc::box(Vec3::Constant(1.0f)));
  btRigidBody body(0.0f, nullptr, shape.get());
  EXPECT_THROW(rigidStateFromBullet(body), chimera::Error);
}

}  // namespace
}  // namespace chimera::bridge::test
