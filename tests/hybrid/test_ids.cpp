// Static geometry and ropes have stable ids like bodies: removal calls, stale ids refused with
// chimera::Error (world unchanged), and ropes turned non-finite are reported as quarantined.
#include <btBulletDynamicsCommon.h>

#include <functional>
#include <string>

#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

// One rigid and one particle body above a ledge, in a world with a ground plane.
void dropScene(HybridWorld& w) {
  w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0, 1.5f, 0)));
  w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(2, 1.5f, 0), Representation::Particles));
}

void expectStale(const std::function<void()>& call, const char* what) {
  try {
    call();
    ADD_FAILURE() << "no chimera::Error for a stale " << what;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

// A ledge removed before the first step is gone from both representations: the bodies above
// it fall onto the ground exactly as in a world that never had it (same state hash after 90
// steps, bit for bit: removal leaves no trace in Bullet or in the particle world). A second
// removal and a default id are refused and change nothing.
TEST(Ids, RemovedStaticIsGoneFromBothRepresentationsAndItsIdIsStale) {
  HybridWorld a, b;
  a.addStaticPlane(Vec3::UnitY(), 0.0f);
  b.addStaticPlane(Vec3::UnitY(), 0.0f);
  const StaticId ledge = a.addStaticBox(Vec3(3, 0.1f, 1), Pose{Vec3(1, 1, 0), Quat::Identity()});
  dropScene(a);
  dropScene(b);
  a.removeStatic(ledge);
  const std::uint64_t before = a.stateHash();
  expectStale([&] { a.removeStatic(ledge); }, "StaticId");
  expectStale([&] { a.removeStatic(StaticId{}); }, "StaticId");
  EXPECT_EQ(a.stateHash(), before);
  simulate(a, 90);
  simulate(b, 90);
  EXPECT_EQ(a.stateHash(), b.stateHash());
  // Both bodies fell past the ledge's top (y = 1.1) onto the ground: centres below 0.3 m.
  for (BodyId id : a.bodies()) EXPECT_LT(a.centerOfMass(id).y(), 0.3f);
  // The slot is reused with a new generation; the old id stays stale.
  const StaticId again = a.addStaticBox(Vec3(1, 0.1f, 1), Pose{Vec3(0, 5, 0), Quat::Identity()});
  EXPECT_EQ(again.index, ledge.index);
  EXPECT_NE(again.generation, ledge.generation);
  expectStale([&] { a.removeStatic(ledge); }, "StaticId");
  EXPECT_NO_THROW(a.removeStatic(again));
}

RopeDef ropeAt(float x) {
  RopeDef r;
  for (int i = 0; i <= 10; ++i) r.points.push_back(Vec3(x, 2.0f - 0.1f * float(i), 0));
  return r;
}

// A destroyed rope leaves the world as if it had never been created (state hash equal to a
// world with only the other rope, after 90 steps), its id is stale everywhere, and a body it
// was pinned to may switch to particles again.
TEST(Ids, DestroyedRopeLeavesNoTraceAndItsIdIsStale) {
  HybridWorld a, b;
  for (HybridWorld* w : {&a, &b}) w->addStaticPlane(Vec3::UnitY(), 0.0f);
  const BodyId anchor = a.createBody(boxDef(Vec3::Constant(0.25f), 50.0f, Vec3(-3, 0.25f, 0)));
  b.createBody(boxDef(Vec3::Constant(0.25f), 50.0f, Vec3(-3, 0.25f, 0)));
  RopeDef pinned = ropeAt(-3.0f);
  pinned.points = {Vec3(-3, 0.6f, 0), Vec3(-3, 0.8f, 0), Vec3(-3, 1.0f, 0)};
  pinned.startBody = anchor;
  pinned.startLocal = Vec3(0, 0.35f, 0);
  const RopeId gone = a.createRope(pinned);
  EXPECT_THROW(a.requestSwitch(anchor, Representation::Particles), Error);  // pinned
  a.createRope(ropeAt(3.0f));
  b.createRope(ropeAt(3.0f));
  a.destroyRope(gone);
  const std::uint64_t before = a.stateHash();
  expectStale([&] { a.destroyRope(gone); }, "RopeId");
  expectStale([&] { (void)a.ropePositions(gone); }, "RopeId");
  expectStale([&] { a.destroyRope(RopeId{}); }, "RopeId");
  EXPECT_EQ(a.stateHash(), before);
  simulate(a, 90);
  simulate(b, 90);
  EXPECT_EQ(a.stateHash(), b.stateHash());
  EXPECT_NO_THROW(a.requestSwitch(anchor, Representation::Particles));  // no pin left
  const RopeId reused = a.createRope(ropeAt(6.0f));
  EXPECT_EQ(reused.index, gone.index);
  EXPECT_NE(reused.generation, gone.generation);
  expectStale([&] { (void)a.ropePositions(gone); }, "RopeId");
}

// A rope pulled by its pin to a body thrown at 1e37 m/s (through the Bullet escape hatch; a
// finite speed no body can carry) overflows to non-finite values within a few steps: the step
// reports the rope as quarantined, and its particles stay finite (restored).
TEST(Ids, NonFiniteRopeIsReportedAsQuarantined) {
  HybridWorld w;
  const BodyId anchor = w.createBody(boxDef(Vec3::Constant(0.25f), 1.0f, Vec3(0, 3, 0)));
  RopeDef r = ropeAt(0.0f);
  r.points = {Vec3(0, 3.35f, 0), Vec3(0, 3.55f, 0), Vec3(0, 3.75f, 0)};
  r.startBody = anchor;
  r.startLocal = Vec3(0, 0.35f, 0);
  const RopeId rope = w.createRope(r);
  simulate(w, 2);
  EXPECT_TRUE(w.lastReport().quarantinedRopes.empty());
  w.bulletBody(anchor)->setLinearVelocity(btVector3(1e37f, 0, 0));
  bool reported = false;
  for (int i = 0; i < 10 && !reported; ++i) {
    const HybridStepReport& rep = w.step();
    for (RopeId q : rep.quarantinedRopes) reported = reported || q == rope;
  }
  EXPECT_TRUE(reported);
  for (const Vec3& x : w.ropePositions(rope)) EXPECT_TRUE(x.allFinite());
}

// structureVersion() advances exactly at structural changes (the Python bindings trust it to
// decide whether a particle view still points at live storage): creation, destruction, ropes,
// and a step that switched a body; it stays put through steps that change no structure,
// through static geometry and through refused calls.
TEST(Ids, StructureVersionAdvancesAtStructuralChangesOnly) {
  HybridWorld w;
  std::uint64_t v = w.structureVersion();
  EXPECT_EQ(v, 0u);
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  EXPECT_EQ(w.structureVersion(), v);
  const BodyId a = w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0, 1.5f, 0)));
  EXPECT_GT(w.structureVersion(), v);
  v = w.structureVersion();
  simulate(w, 5);  // nothing switches
  EXPECT_EQ(w.structureVersion(), v);
  EXPECT_THROW(w.createBody(boxDef(Vec3::Constant(-1.0f), 1.0f, Vec3(0, 1, 0))), Error);
  EXPECT_THROW(w.destroyBody(BodyId{}), Error);
  EXPECT_EQ(w.structureVersion(), v);
  w.requestSwitch(a, Representation::Particles);
  EXPECT_EQ(w.structureVersion(), v);  // queued, not applied
  w.step();
  ASSERT_EQ(w.representation(a), Representation::Particles);
  EXPECT_GT(w.structureVersion(), v);
  v = w.structureVersion();
  w.requestSwitch(a, Representation::Rigid);
  w.step();
  ASSERT_EQ(w.representation(a), Representation::Rigid);
  EXPECT_GT(w.structureVersion(), v);
  v = w.structureVersion();
  const RopeId r = w.createRope(ropeAt(1.0f));
  EXPECT_GT(w.structureVersion(), v);
  v = w.structureVersion();
  w.destroyRope(r);
  EXPECT_GT(w.structureVersion(), v);
  v = w.structureVersion();
  w.destroyBody(a);
  EXPECT_GT(w.structureVersion(), v);
}

}  // namespace
}  // namespace chimera::test
