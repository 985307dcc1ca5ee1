// The remaining collider shapes, and rigid proxies: bodies simulated elsewhere that particles
// touch both ways (contacts and attachments), with momentum conserved between the two.
#include <gtest/gtest.h>

#include <cmath>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

constexpr float kDt = 1.0f / 60.0f;

TEST(ShapeDistance, CylinderConeAndHullAgreeWithGeometry) {
  const Pose at{};
  const Collider cyl = Collider::cylinder(0.5f, 1.0f, at);
  EXPECT_NEAR(closestSurface(cyl, Vec3(2, 0, 0)).distance, 1.5f, 1e-6f);
  EXPECT_NEAR(closestSurface(cyl, Vec3(0, 3, 0)).distance, 2.0f, 1e-6f);
  EXPECT_NEAR(closestSurface(cyl, Vec3(1.5f, 2, 0)).distance, std::sqrt(2.0f), 1e-6f);  // rim
  EXPECT_NEAR(closestSurface(cyl, Vec3(0.4f, 0, 0)).distance, -0.1f, 1e-6f);
  EXPECT_TRUE(closestSurface(cyl, Vec3(0, 0.95f, 0)).normal.isApprox(Vec3::UnitY()));

  const Collider cone = Collider::cone(1.0f, 1.0f, at);  // base y = -1 radius 1, apex y = 1
  EXPECT_NEAR(closestSurface(cone, Vec3(0, 2, 0)).distance, 1.0f, 1e-6f);       // above apex
  EXPECT_NEAR(closestSurface(cone, Vec3(0, -2, 0)).distance, 1.0f, 1e-6f);      // below base
  EXPECT_NEAR(closestSurface(cone, Vec3(0, -0.9f, 0)).distance, -0.1f, 1e-6f);  // near base
  // A point on the slant's outward normal through the slant's middle (0.5, 0).
  const Vec3 n(2 / std::sqrt(5.0f), 1 / std::sqrt(5.0f), 0);
  EXPECT_NEAR(closestSurface(cone, Vec3(0.5f, 0, 0) + 0.3f * n).distance, 0.3f, 1e-5f);
  EXPECT_TRUE(closestSurface(cone, Vec3(0.5f, 0, 0) + 0.3f * n).normal.isApprox(n, 1e-5f));

  std::vector<Eigen::Vector4f> planes;  // the unit cube [-1, 1]^3 as a hull
  for (int k = 0; k < 3; ++k)
    for (float sgn : {-1.0f, 1.0f}) {
      Eigen::Vector4f pl = Eigen::Vector4f::Zero();
      pl[k] = sgn;
      pl.w() = 1.0f;
      planes.push_back(pl);
    }
  const Collider hull = Collider::convexHull(planes, at);
  const Collider box = Collider::box(Vec3::Ones(), at);
  for (const Vec3& p : {Vec3(0.2f, 0.5f, -0.3f), Vec3(1.5f, 0, 0), Vec3(0, -0.99f, 0.1f)})
    EXPECT_NEAR(closestSurface(hull, p).distance, closestSurface(box, p).distance, 1e-6f);
}

TEST(StaticShapes, ParticleRestsOnCylinderAndHull) {
  for (int kind = 0; kind < 2; ++kind) {
    ParticleWorld world;
    Collider c = Collider::cylinder(0.5f, 0.5f, Pose{});
    if (kind == 1) {
      std::vector<Eigen::Vector4f> planes;  // a tetrahedron-like wedge with a flat top at y=0.5
      planes.push_back({0, 1, 0, 0.5f});
      planes.push_back({0, -1, 0, 0.5f});
      planes.push_back({1, 0, 0, 1});
      planes.push_back({-1, 0, 0, 1});
      planes.push_back({0, 0, 1, 1});
      planes.push_back({0, 0, -1, 1});
      c = Collider::convexHull(planes, Pose{});
    }
    c.material = Material{1, 1, 0};
    world.addCollider(c);
    GroupDef def;
    ParticleDef p;
    p.position = Vec3(0.1f, 1.0f, 0);
    def.particles.push_back(p);
    def.material = Material{1, 1, 0};
    const GroupHandle g = world.addGroup(def);
    for (int s = 0; s < 90; ++s) world.step(kDt);
    EXPECT_NEAR(world.positions(g)[0].y(), 0.5f + p.radius, 1e-3f) << kind;
  }
}

// Linear momentum of the proxy plus the particles, and angular momentum about the origin.
struct Momenta {
  Vec3 linear, angular;
};
Momenta total(const ParticleWorld& w, ProxyHandle p, float mass, const Vec3& inertia) {
  Momenta m{Vec3::Zero(), Vec3::Zero()};
  for (GroupHandle g : w.groups()) {
    m.linear += w.linearMomentum(g);
    m.angular += w.angularMomentum(g, Vec3::Zero());
  }
  const Pose pose = w.rigidProxyPose(p);
  const Vec3 v = w.rigidProxyLinearVelocity(p), omega = w.rigidProxyAngularVelocity(p);
  const Mat3 r = pose.orientation.toRotationMatrix();
  m.linear += mass * v;
  m.angular += pose.position.cross(mass * v) + r * inertia.asDiagonal() * r.transpose() * omega;
  return m;
}

// Zero gravity: a rigid particle cluster hits a free box proxy off centre. Contacts are
// two-body, so momentum is conserved: 1e-4 relative linear, 2e-3 angular. The angular bound is
// set by position-based contacts: a position correction moves the cluster's centre by d
// without a matching momentum, which changes angular momentum about the origin by d x P
// (first order in the sub-step; measured 1.1e-3 with friction, 1e-5 without).
TEST(RigidProxy, ClusterHittingAFreeBoxConservesMomentum) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  const float mass = 2.0f;
  const Vec3 half(0.3f, 0.3f, 0.3f);
  const Vec3 inertia = Vec3::Constant(mass / 12.0f * (0.6f * 0.6f + 0.6f * 0.6f));
  RigidProxyDef def;
  def.shapes.push_back(Collider::box(half, Pose{}));
  def.mass = mass;
  def.inertia = inertia;
  const ProxyHandle box = world.addRigidProxy(def);
  world.addGroup(cube(3, 0.05f, Vec3(-1.0f, 0.15f, 0.05f), 1.0f, 1.0f, Vec3(3, 0, 0)));
  const Momenta before = total(world, box, mass, inertia);
  Vec3 impulse = Vec3::Zero();
  for (int i = 0; i < 40; ++i) {
    world.step(kDt);
    impulse += world.rigidProxyImpulse(box).linear;
  }
  const Momenta after = total(world, box, mass, inertia);
  EXPECT_GT(world.rigidProxyLinearVelocity(box).x(), 0.5f);      // it was hit
  EXPECT_GT(world.rigidProxyAngularVelocity(box).norm(), 0.1f);  // off centre: it spins
  EXPECT_LT((after.linear - before.linear).norm() / before.linear.norm(), 1e-4f);
  EXPECT_LT((after.angular - before.angular).norm() / before.angular.norm(), 2e-3f);
  // The reported impulses are what the box received.
  EXPECT_LT((impulse - mass * world.rigidProxyLinearVelocity(box)).norm(), 1e-4f);
}

TEST(RigidProxy, KinematicBodyPushesParticlesAndReportsTheImpulse) {
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
  RigidProxyDef def;
  def.shapes.push_back(Collider::box(Vec3(0.5f, 0.25f, 0.5f), Pose{}));
  def.mass = 0.0f;  // kinematic: infinite mass
  def.pose.position = Vec3(0, 0.25f, 0);
  const ProxyHandle table = world.addRigidProxy(def);
  GroupDef p;
  ParticleDef particle;
  particle.mass = 2.0f;
  particle.position = Vec3(0, 0.6f, 0);
  p.particles.push_back(particle);
  const GroupHandle g = world.addGroup(p);
  for (int i = 0; i < 60; ++i) {
    world.setRigidProxyState(table, def.pose, Vec3::Zero(), Vec3::Zero());
    world.step(kDt);
  }
  EXPECT_NEAR(world.positions(g)[0].y(), 0.5f + particle.radius, 1e-3f);
  // At rest the particle's weight goes into the table: m g dt per step (1%).
  EXPECT_NEAR(world.rigidProxyImpulse(table).linear.y(), -2.0f * 9.81f * kDt,
              0.01f * 2 * 9.81f * kDt);
}

// GroupDef::collideWithColliders and collideWithProxies are independent: a particle dropped on
// a kinematic table (a proxy, top at y = 0.5) standing on the ground plane (a static collider,
// y = 0) rests on whichever of the two its group collides with. Tolerance 1 mm: a resting
// contact sits within the solver's slop (pre-stabilisation stops at 0.1 mm); the wrong flag
// puts the particle 0.5 m away.
struct TableOnGround {
  ParticleWorld world;
  RigidProxyDef def;
  ProxyHandle table;
  GroupHandle g;
  float mass = 2.0f, radius = 0.05f;

  TableOnGround(bool colliders, bool proxies) {
    world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
    def.shapes.push_back(Collider::box(Vec3(0.5f, 0.25f, 0.5f), Pose{}));
    def.mass = 0.0f;  // kinematic
    def.pose.position = Vec3(0, 0.25f, 0);
    table = world.addRigidProxy(def);
    GroupDef p;
    ParticleDef particle;
    particle.mass = mass;
    particle.radius = radius;
    particle.position = Vec3(0, 0.6f, 0);
    p.particles.push_back(particle);
    p.collideWithColliders = colliders;
    p.collideWithProxies = proxies;
    g = world.addGroup(p);
  }
  // One second; returns the particle's height.
  float run() {
    for (int i = 0; i < 60; ++i) {
      world.setRigidProxyState(table, def.pose, Vec3::Zero(), Vec3::Zero());
      world.step(kDt);
    }
    return world.positions(g)[0].y();
  }
};

TEST(GroupFlags, NoCollidersStillTouchesProxies) {
  TableOnGround scene(/*colliders=*/false, /*proxies=*/true);
  EXPECT_NEAR(scene.run(), 0.5f + scene.radius, 1e-3f);
  // The table carries the weight: m g dt per step (1%, as above).
  EXPECT_NEAR(scene.world.rigidProxyImpulse(scene.table).linear.y(), -scene.mass * 9.81f * kDt,
              0.01f * scene.mass * 9.81f * kDt);
}

TEST(GroupFlags, NoProxiesStillTouchesColliders) {
  TableOnGround scene(/*colliders=*/true, /*proxies=*/false);
  EXPECT_NEAR(scene.run(), scene.radius, 1e-3f);  // through the table, onto the ground
  // No proxy contact at all: exactly no impulse.
  EXPECT_EQ(scene.world.rigidProxyImpulse(scene.table).linear, Vec3::Zero());
}

// A chain of particles hanging from a free proxy in zero gravity, set swinging: the proxy
// feels the pull (two-way), and total momentum is conserved.
TEST(RigidProxy, AttachedChainPullsTheBody) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  RigidProxyDef def;
  def.shapes.push_back(Collider::box(Vec3(0.2f, 0.2f, 0.2f), Pose{}));
  def.mass = 1.0f;
  def.inertia = Vec3::Constant(1.0f / 12.0f * 0.32f);
  const ProxyHandle body = world.addRigidProxy(def);
  GroupDef chain;
  for (int i = 0; i < 5; ++i) {
    ParticleDef p;
    p.position = Vec3(0, -0.26f - 0.1f * i, 0);
    p.mass = 0.2f;
    p.velocity = Vec3(1, 0, 0);
    chain.particles.push_back(p);
    if (i > 0)
      chain.distances.push_back({static_cast<std::uint32_t>(i - 1), static_cast<std::uint32_t>(i)});
  }
  const GroupHandle g = world.addGroup(chain);
  world.attachToProxy(g, 0, body, Vec3(0, -0.26f, 0));
  const Momenta before = total(world, body, def.mass, def.inertia);
  for (int i = 0; i < 60; ++i) world.step(kDt);
  const Momenta after = total(world, body, def.mass, def.inertia);
  EXPECT_GT(world.rigidProxyLinearVelocity(body).x(), 0.2f);  // dragged along
  EXPECT_LT((after.linear - before.linear).norm() / before.linear.norm(), 1e-4f);
  // The first particle stays on the body's attachment point (hard constraint, 1 mm).
  const Pose pose = world.rigidProxyPose(body);
  EXPECT_LT(
      (world.positions(g)[0] - (pose.position + pose.orientation * Vec3(0, -0.26f, 0))).norm(),
      1e-3f);
}

// A 20 kg cluster landing on a 1 kg free proxy pushes it away; with the proxy's mass scaled
// (its own world holds it up) it barely moves, and the impulse exchanged is the same physics:
// equal and opposite, reported exactly.
TEST(RigidProxy, MassScaleKeepsASupportedBodyInPlace) {
  float moved[2];
  for (int scaled = 0; scaled < 2; ++scaled) {
    ParticleWorld world;
    RigidProxyDef def;
    def.shapes.push_back(Collider::box(Vec3(0.5f, 0.1f, 0.5f), Pose{}));
    def.mass = 1.0f;
    def.inertia = Vec3::Constant(0.1f);
    const ProxyHandle p = world.addRigidProxy(def);
    if (scaled) world.setRigidProxyMassScale(p, 1000.0f);
    const GroupHandle g = world.addGroup(cube(3, 0.05f, Vec3(0, 0.26f, 0), 20.0f));
    Vec3 total = Vec3::Zero();
    for (int i = 0; i < 30; ++i) {
      world.step(kDt);
      total += world.rigidProxyImpulse(p).linear;
    }
    moved[scaled] = world.rigidProxyPose(p).position.norm();
    // Reported impulse = momentum the proxy gained times its (scaled) mass.
    const float effectiveMass = scaled ? 1000.0f : 1.0f;
    EXPECT_LT((total - effectiveMass * world.rigidProxyLinearVelocity(p)).norm(),
              1e-3f * std::max(1.0f, total.norm()));
    EXPECT_EQ(world.contactCount(g) > 0, true);
  }
  EXPECT_GT(moved[0], 0.5f);  // pushed away
  // Held: with 1000x the mass, the weight's impulse moves it 1000x less (only the particle
  // world's own step is simulated here; no owner resets its pose).
  EXPECT_LT(moved[1], moved[0] / 20.0f);
}

TEST(RigidProxy, AngularImpulseAboutOriginIsConsistent) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  RigidProxyDef def;
  def.shapes.push_back(Collider::box(Vec3(0.3f, 0.3f, 0.3f), Pose{}));
  def.pose.position = Vec3(2, 1, 0);
  const ProxyHandle p = world.addRigidProxy(def);
  const GroupHandle g =
      world.addGroup(cube(2, 0.05f, Vec3(1.2f, 1.2f, 0.1f), 1.0f, 1.0f, Vec3(4, 0, 0)));
  EXPECT_EQ(world.contactCount(g), 0u);
  bool touched = false;
  for (int i = 0; i < 20 && !touched; ++i) {
    world.step(kDt);
    const ProxyImpulse j = world.rigidProxyImpulse(p);
    if (j.linear.norm() == 0.0f) continue;
    touched = true;
    // About the origin = about the centre plus c x J, with c within the step's travel.
    const Vec3 c = world.rigidProxyPose(p).position;
    EXPECT_LT((j.angularAboutOrigin - c.cross(j.linear) - j.angular).norm(),
              0.05f * j.linear.norm());
  }
  EXPECT_TRUE(touched);
}

TEST(RigidProxy, BadInputAndStaleHandles) {
  ParticleWorld world;
  RigidProxyDef def;
  EXPECT_THROW(world.addRigidProxy(def), Error);  // no shapes
  def.shapes.push_back(Collider::sphere(0.5f, Vec3::Zero()));
  def.mass = -1.0f;
  EXPECT_THROW(world.addRigidProxy(def), Error);
  def.mass = 1.0f;
  def.inertia = Vec3(1, 0, 1);
  EXPECT_THROW(world.addRigidProxy(def), Error);
  def.inertia = Vec3::Ones();
  const ProxyHandle p = world.addRigidProxy(def);
  EXPECT_THROW(world.setRigidProxyState(p, Pose{Vec3(NAN, 0, 0), Quat::Identity()}, Vec3::Zero(),
                                        Vec3::Zero()),
               Error);
  EXPECT_THROW(world.setRigidProxyMassScale(p, 0.5f), Error);
  world.removeRigidProxy(p);
  EXPECT_THROW(world.rigidProxyImpulse(p), Error);
  EXPECT_THROW(world.removeRigidProxy(p), Error);
}

}  // namespace
}  // namespace chimera::pbd
