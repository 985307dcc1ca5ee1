// Bad input: stale ids, destroyed bodies, switches of missing bodies, invalid definitions and
// settings throw chimera::Error and leave the world unchanged.
#include <btBulletDynamicsCommon.h>

#include <cmath>

#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

TEST(BadInput, DefaultIdIsInvalidAndStaleIdsAreDetected) {
  HybridWorld w;
  EXPECT_FALSE(BodyId{}.isSet());
  EXPECT_FALSE(w.contains(BodyId{}));
  EXPECT_THROW(w.centerOfMass(BodyId{}), Error);
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 1, 0)));
  w.destroyBody(a);
  EXPECT_FALSE(w.contains(a));
  EXPECT_THROW(w.transform(a), Error);
  EXPECT_THROW(w.destroyBody(a), Error);
  EXPECT_THROW(w.requestSwitch(a, Representation::Particles), Error);
  EXPECT_THROW(w.applyImpulse(a, Vec3::UnitX(), Vec3::Zero()), Error);
  EXPECT_THROW(w.bulletBody(a), Error);
  // The slot is reused with a new generation: the old id stays stale.
  const BodyId b = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 1, 0)));
  EXPECT_EQ(b.index, a.index);
  EXPECT_NE(b.generation, a.generation);
  EXPECT_THROW(w.linearVelocity(a), Error);
  EXPECT_NO_THROW(w.linearVelocity(b));
}

TEST(BadInput, DestroyedBodyWithQueuedSwitchIsNotSwitched) {
  HybridWorld w;
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 1, 0)));
  w.requestSwitch(a, Representation::Particles);
  w.destroyBody(a);
  EXPECT_TRUE(w.step().switches.empty());
  EXPECT_EQ(w.particleWorld().particleCount(), 0u);
}

TEST(BadInput, InvalidDefinitionsThrowAndLeaveTheWorldUnchanged) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 1, 0)));
  simulate(w, 3);
  const std::uint64_t hash = w.stateHash();
  const std::size_t count = w.bodyCount();
  auto expectRejected = [&](const BodyDef& d, const char* field) {
    try {
      w.createBody(d);
      ADD_FAILURE() << "accepted a bad " << field;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
    EXPECT_EQ(w.bodyCount(), count);
    EXPECT_EQ(w.stateHash(), hash);
  };
  const BodyDef good = boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 3, 0));
  BodyDef d = good;
  d.mass = 0.0f;
  expectRejected(d, "mass");
  d = good;
  d.mass = std::nanf("");
  expectRejected(d, "mass");
  d = good;
  d.pose.position.x() = INFINITY;
  expectRejected(d, "position");
  d = good;
  d.pose.orientation = Quat(2, 0, 0, 0);
  expectRejected(d, "orientation");
  d = good;
  d.material.friction = -1.0f;
  expectRejected(d, "friction");
  d = good;
  d.material.restitution = 1.5f;
  expectRejected(d, "restitution");
  d = good;
  d.linearVelocity.y() = NAN;
  expectRejected(d, "linearVelocity");
  d = good;
  d.shape.halfExtents.x() = -0.1f;
  expectRejected(d, "half");
  d = good;
  d.cluster.particleRadius = 0.0f;
  expectRejected(d, "adius");
  d = good;
  d.policies.impact = {true, -1.0f};
  expectRejected(d, "threshold");
  d = good;
  d.policies.fracture.enabled = true;
  expectRejected(d, "breakable");
  // Pre-fracture and debris settings (ClusterSettings::preFracture, debrisLifetime), in both
  // representations: the template is built at creation.
  for (Representation rep : {Representation::Rigid, Representation::Particles}) {
    BodyDef broken = good;
    broken.representation = rep;
    broken.cluster.model = bridge::ClusterModel::DistanceNetwork;
    broken.cluster.breakable = true;
    broken.cluster.breakStrain = 0.1f;
    broken.cluster.preFracture.pieces = 3;
    d = broken;
    d.cluster.preFracture.weakening = 0.0f;
    expectRejected(d, "preFracture.weakening");
    d = broken;
    d.cluster.preFracture.seeds = {Vec3(0, 0, INFINITY)};
    expectRejected(d, "preFracture.seeds[0]");
    d = broken;
    d.cluster.model = bridge::ClusterModel::ShapeMatching;
    expectRejected(d, "preFracture needs links");
    d = broken;
    d.cluster.debrisLifetime = -1.0f;
    expectRejected(d, "debrisLifetime");
  }
  EXPECT_THROW(w.addStaticPlane(Vec3::Zero(), 0.0f), Error);
  EXPECT_THROW(w.addStaticBox(Vec3(1, -1, 1), Pose{}), Error);
  EXPECT_THROW(w.applyImpulse(w.bodies()[0], Vec3(NAN, 0, 0), Vec3::Zero()), Error);
  EXPECT_EQ(w.stateHash(), hash);
}

TEST(BadInput, InvalidSettingsThrow) {
  HybridSettings s;
  s.fixedDt = 0.0f;
  EXPECT_THROW(HybridWorld{s}, Error);
  s = {};
  s.substeps = 0;
  EXPECT_THROW(HybridWorld{s}, Error);
  s = {};
  s.gravity.x() = NAN;
  EXPECT_THROW(HybridWorld{s}, Error);
}

}  // namespace
}  // namespace chimera::test

namespace chimera::test {
namespace {

// A Bullet body that turns non-finite (here through the escape hatch) is quarantined: reported
// once, back at its last finite pose with zero velocity, out of the Bullet world so its
// neighbours stay finite; setVelocity returns it to the simulation.
TEST(BadInput, NonFiniteRigidBodyIsQuarantinedAndReported) {
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId bad = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(0, 0.3f, 0)));
  // A rigid neighbour in another Bullet island, and a cluster resting on the bad body (its
  // proxy must not carry the NaN into the particles).
  const BodyId next = w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(3, 0.3f, 0)));
  const BodyId cluster = w.createBody(
      boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0, 0.82f, 0), Representation::Particles));
  simulate(w, 30);
  const Pose before = w.transform(bad);
  w.bulletBody(bad)->setLinearVelocity(btVector3(std::nanf(""), 0, 0));
  const HybridStepReport& r = w.step();
  ASSERT_EQ(r.quarantined.size(), 1u);
  EXPECT_EQ(r.quarantined[0], bad);
  EXPECT_EQ(w.representation(bad), Representation::Rigid);
  EXPECT_TRUE((w.transform(bad).position - before.position).norm() < 1e-6f);
  EXPECT_EQ(w.linearVelocity(bad), Vec3::Zero());
  simulate(w, 30);  // nothing else is poisoned, and the report names it only once
  EXPECT_TRUE(w.lastReport().quarantined.empty());
  for (BodyId id : {bad, next, cluster}) {
    EXPECT_TRUE(w.centerOfMass(id).allFinite());
    EXPECT_TRUE(w.linearVelocity(id).allFinite());
  }
  EXPECT_TRUE((w.transform(bad).position - before.position).norm() < 1e-6f);  // frozen
  w.setVelocity(bad, Vec3::Zero(), Vec3::Zero());                             // back in
  simulate(w, 30);
  EXPECT_TRUE(w.centerOfMass(bad).allFinite());
  EXPECT_GT(w.centerOfMass(bad).y(), 0.2f);
}

}  // namespace
}  // namespace chimera::test
