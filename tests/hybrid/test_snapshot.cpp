// Snapshots (hybrid/README.md, "Snapshots"): saveSnapshot / restoreSnapshot of a mixed scene,
// checked as physics (restored worlds evolve as the original) and as a format (round trips,
// every truncation and byte flips refused with the world unchanged).
#include <chimera/hybrid/hybrid.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "hybrid_fixtures.h"

namespace chimera {
namespace {

using test::boxDef;
using test::simulate;
using Bytes = std::vector<std::uint8_t>;

// The format's checksum (CRC-32, IEEE 802.3), to reseal bytes a test has changed on purpose.
std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}
void reseal(Bytes& b) {
  const std::uint32_t c = crc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + std::size_t(i)] = std::uint8_t(c >> (8 * i));
}

// Every body's id and representation, every rope's particles: what "the same world" means to
// a caller, besides stateHash.
struct Scene {
  HybridWorld world;
  BodyId ground, pendulum, bob, cluster, boxA, boxB, anchor, gone;
  RopeId rope;
  JointId hinge, ball;
  StaticId floor, ledge;
};

// A mixed scene: the ground and a static ledge; two stacked rigid boxes; a cluster falling on
// them; a two-body pendulum (a rigid arm on a ball joint to the world, a particle bob on a
// hinge to the arm); a rope pinned to a rigid box lying on the ledge, its other end hanging
// free; a body created and destroyed (a free slot with generation 1). Stepped `steps` steps,
// then a switch is queued (box B to particles) that the next step applies.
void build(Scene& s, int steps) {
  HybridWorld& w = s.world;
  s.floor = w.addStaticPlane(Vec3::UnitY(), 0.0f, Material{0.6f, 0.1f});
  s.ledge = w.addStaticBox(Vec3(0.5f, 0.1f, 0.5f), Pose{Vec3(3.0f, 1.0f, 0.0f), Quat::Identity()});
  s.boxA = w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(0.0f, 0.2f, 0.0f)));
  s.boxB = w.createBody(boxDef(Vec3::Constant(0.2f), 1.0f, Vec3(0.0f, 0.6f, 0.0f)));
  BodyDef c =
      boxDef(Vec3::Constant(0.15f), 1.5f, Vec3(0.05f, 1.3f, 0.02f), Representation::Particles);
  c.cluster.particleRadius = 0.05f;
  s.cluster = w.createBody(c);
  // Pendulum: arm from (-2, 2, 0) hanging along -y, bob at its end.
  BodyDef arm = boxDef(Vec3(0.05f, 0.25f, 0.05f), 1.0f, Vec3(-2.0f, 1.75f, 0.0f));
  s.pendulum = w.createBody(arm);
  BodyDef bob =
      boxDef(Vec3::Constant(0.1f), 0.5f, Vec3(-2.0f, 1.4f, 0.0f), Representation::Particles);
  bob.cluster.particleRadius = 0.05f;
  bob.linearVelocity = Vec3(0.5f, 0.0f, 0.3f);
  s.bob = w.createBody(bob);
  JointDef j;
  j.kind = JointKind::Ball;
  j.bodyA = s.pendulum;
  j.anchorA = Vec3(0.0f, 0.25f, 0.0f);
  j.anchorB = Vec3(-2.0f, 2.0f, 0.0f);
  s.ball = w.addJoint(j);
  JointDef h;
  h.kind = JointKind::Hinge;
  h.bodyA = s.pendulum;
  h.bodyB = s.bob;
  h.anchorA = Vec3(0.0f, -0.25f, 0.0f);
  h.anchorB = Vec3(0.0f, 0.1f, 0.0f);
  h.axis = Vec3::UnitZ();
  s.hinge = w.addJoint(h);
  s.anchor = w.createBody(boxDef(Vec3::Constant(0.1f), 3.0f, Vec3(3.0f, 1.2f, 0.0f)));
  RopeDef r;
  for (int k = 0; k < 8; ++k) r.points.push_back(Vec3(3.0f + 0.1f * float(k), 1.3f, 0.0f));
  r.startBody = s.anchor;
  r.startLocal = Vec3(0.0f, 0.1f, 0.0f);
  s.rope = w.createRope(r);
  s.gone = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(5.0f, 2.0f, 0.0f)));
  w.destroyBody(s.gone);
  simulate(w, steps);
  w.requestSwitch(s.boxB, Representation::Particles);
}

// Largest distance between the two worlds' bodies (centres of mass) and rope particles, m.
float maxDifference(const HybridWorld& a, const HybridWorld& b, RopeId rope) {
  float d = 0.0f;
  for (BodyId id : a.bodies()) d = std::max(d, (a.centerOfMass(id) - b.centerOfMass(id)).norm());
  const auto xa = a.ropePositions(rope), xb = b.ropePositions(rope);
  for (std::size_t k = 0; k < xa.size(); ++k) d = std::max(d, (xa[k] - xb[k]).norm());
  return d;
}

TEST(Snapshot, TwoWorldsRestoredFromOneSnapshotEvolveBitIdentically) {
  Scene s;
  build(s, 30);
  const Bytes snap = s.world.saveSnapshot();
  HybridWorld a, b;
  a.restoreSnapshot(snap);
  b.restoreSnapshot(snap);
  ASSERT_EQ(a.stateHash(), b.stateHash());
  ASSERT_EQ(a.stateHash(), s.world.stateHash());
  for (int k = 0; k < 120; ++k) {
    a.step();
    b.step();
    ASSERT_EQ(a.stateHash(), b.stateHash()) << "step " << k;
  }
  // The queued switch happened in both, and the scene did move (the test can fail).
  EXPECT_EQ(a.representation(s.boxB), Representation::Particles);
  EXPECT_GT((a.centerOfMass(s.bob) - s.world.centerOfMass(s.bob)).norm(), 1e-3f);
}

TEST(Snapshot, RestoredWorldFollowsTheOriginalWithin1e4MetresOverOneSecond) {
  Scene s;
  build(s, 30);
  HybridWorld restored;
  restored.restoreSnapshot(s.world.saveSnapshot());
  float worst = 0.0f;
  for (int k = 0; k < 60; ++k) {
    s.world.step();
    restored.step();
    worst = std::max(worst, maxDifference(s.world, restored, s.rope));
  }
  std::printf("restored vs original over 1 s: max position difference %.3g m\n", worst);
  // The bound (measured 6.2e-5 m, in the cluster and the rope that touch the others).
  // Bullet's contact manifolds are restored with their warm-starting impulses (without them a
  // resting box got a 1 cm/s kick in the first step, the rope's anchor 0.1 m/s, and the worlds
  // parted by 3 cm); what still differs by float rounding: the proxies are made again in
  // another order, the particle joint's and the clusters' rest shapes are derived again from
  // their templates, and Bullet's joint constraints start from zero impulses.
  EXPECT_LE(worst, 1e-4f);
}

TEST(Snapshot, IdsRepresentationsEnergyAndMomentumEqualRightAfterRestore) {
  Scene s;
  build(s, 20);
  HybridWorld& w = s.world;
  HybridWorld r;
  const std::uint64_t version = r.structureVersion();
  r.restoreSnapshot(w.saveSnapshot());
  ASSERT_EQ(r.bodies(), w.bodies());
  EXPECT_EQ(r.joints(), w.joints());
  EXPECT_EQ(r.stepCount(), w.stepCount());
  // A restore is a structural change of the restored world (spans into it turn stale).
  EXPECT_GT(r.structureVersion(), version);
  EXPECT_FALSE(r.contains(s.gone));
  for (BodyId id : w.bodies()) {
    EXPECT_EQ(r.representation(id), w.representation(id));
    EXPECT_EQ(r.switchPending(id), w.switchPending(id));
    // Bit for bit: Bullet's velocities and the particles' are restored exactly.
    EXPECT_EQ(r.kineticEnergy(id), w.kineticEnergy(id));
    EXPECT_EQ(r.linearMomentum(id), w.linearMomentum(id));
    EXPECT_EQ(r.angularMomentum(id), w.angularMomentum(id));
    EXPECT_EQ(r.centerOfMass(id), w.centerOfMass(id));
  }
  EXPECT_TRUE(r.switchPending(s.boxB));
  EXPECT_EQ(r.stateHash(), w.stateHash());
  // Ids handed out next are the original's: the body slot freed by `gone` (generation 1).
  const BodyDef d = boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(-4.0f, 1.0f, 0.0f));
  const BodyId nw = w.createBody(d), nr = r.createBody(d);
  EXPECT_EQ(nw, nr);
  EXPECT_EQ(nr.index, s.gone.index);
  EXPECT_EQ(nr.generation, s.gone.generation + 1);
  EXPECT_EQ(w.addStaticPlane(Vec3::UnitX(), -10.0f), r.addStaticPlane(Vec3::UnitX(), -10.0f));
  w.removeJoint(s.hinge);
  r.removeJoint(s.hinge);
  JointDef j;
  j.bodyA = nw;
  j.anchorB = Vec3(-4.0f, 1.0f, 0.0f);
  EXPECT_EQ(w.addJoint(j), r.addJoint(j));
  RopeDef rope;
  rope.points = {Vec3(-6, 1, 0), Vec3(-6, 0.9f, 0)};
  EXPECT_EQ(w.createRope(rope), r.createRope(rope));
}

TEST(Snapshot, SaveRestoreSaveGivesIdenticalBytes) {
  Scene s;
  build(s, 25);
  const Bytes first = s.world.saveSnapshot();
  HybridWorld r;
  r.restoreSnapshot(first);
  EXPECT_EQ(r.saveSnapshot(), first);
  // A world restored over one that already had bodies is the snapshot's world alone.
  Scene other;
  build(other, 3);
  other.world.restoreSnapshot(first);
  EXPECT_EQ(other.world.saveSnapshot(), first);
}

// A breakable slab hit by a ball, stepped until it fractures into rigid fragments with
// templates of their own (section TMPL), then 2 steps more; false if it never fractured.
bool buildFractured(HybridWorld& w) {
  w.addStaticPlane(Vec3::UnitY(), -2.0f);
  w.createBody(test::breakableSlab(4.0f, Vec3::Zero()));
  BodyDef p = boxDef(Vec3::Constant(0.1f), 2.0f, Vec3(0.05f, 0.05f, -1.0f));
  p.shape = bridge::ShapeDesc::sphere(0.1f);
  p.linearVelocity = Vec3(0, 0, 20.0f);
  w.createBody(p);
  bool fractured = false;
  for (int i = 0; i < 120 && !fractured; ++i) fractured = !w.step().fractures.empty();
  simulate(w, 2);
  return fractured;
}

TEST(Snapshot, FragmentsAndTheirTemplatesRoundTrip) {
  // The fragments' templates travel in the snapshot; the restored worlds continue alike.
  HybridWorld w;
  ASSERT_TRUE(buildFractured(w));
  const Bytes snap = w.saveSnapshot();
  HybridWorld a, b;
  a.restoreSnapshot(snap);
  b.restoreSnapshot(snap);
  EXPECT_EQ(a.saveSnapshot(), snap);
  EXPECT_EQ(a.bodies(), w.bodies());
  for (int k = 0; k < 60; ++k) {
    a.step();
    b.step();
    ASSERT_EQ(a.stateHash(), b.stateHash()) << "step " << k;
  }
}

// A world and what it looked like, to check a refused restore changed nothing.
struct Fingerprint {
  std::uint64_t hash, steps, version;  // version: a refusal is no structural change
  std::vector<BodyId> bodies;
  Bytes bytes;
  explicit Fingerprint(const HybridWorld& w)
      : hash(w.stateHash()),
        steps(w.stepCount()),
        version(w.structureVersion()),
        bodies(w.bodies()),
        bytes(w.saveSnapshot()) {}
  bool operator==(const Fingerprint&) const = default;
};

// A small scene (few particles) so that every truncation length can be tried.
void buildSmall(Scene& s) {
  HybridWorld& w = s.world;
  s.floor = w.addStaticPlane(Vec3::UnitY(), 0.0f);
  s.boxA = w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(0.0f, 0.2f, 0.0f)));
  BodyDef c = boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(0.0f, 0.8f, 0.0f), Representation::Particles);
  c.cluster.particleRadius = 0.05f;
  s.cluster = w.createBody(c);
  s.anchor = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(1.0f, 0.1f, 0.0f)));
  RopeDef r;
  r.points = {Vec3(1.0f, 0.3f, 0.0f), Vec3(1.1f, 0.3f, 0.0f), Vec3(1.2f, 0.3f, 0.0f)};
  r.startBody = s.anchor;
  r.startLocal = Vec3(0.0f, 0.1f, 0.0f);
  s.rope = w.createRope(r);
  JointDef j;
  j.bodyA = s.boxA;
  j.bodyB = s.anchor;
  j.anchorA = Vec3(0.5f, 0.0f, 0.0f);
  j.anchorB = Vec3(-0.5f, 0.1f, 0.0f);
  s.ball = w.addJoint(j);
  simulate(w, 10);
  w.requestSwitch(s.boxA, Representation::Particles);
}

TEST(Snapshot, EveryTruncationIsRefusedWithTheWorldUnchanged) {
  Scene src;
  buildSmall(src);
  const Bytes snap = src.world.saveSnapshot();
  // The target: another world with a state of its own.
  Scene target;
  build(target, 5);
  const Fingerprint before(target.world);
  std::printf("snapshot of the small scene: %zu bytes\n", snap.size());
  for (std::size_t n = 0; n < snap.size(); ++n) {
    const std::span<const std::uint8_t> cut(snap.data(), n);
    EXPECT_THROW(target.world.restoreSnapshot(cut), Error) << "length " << n;
  }
  EXPECT_TRUE(Fingerprint(target.world) == before);
  // And it still steps as it would have.
  Scene twin;
  build(twin, 5);
  simulate(target.world, 5);
  simulate(twin.world, 5);
  EXPECT_EQ(target.world.stateHash(), twin.world.stateHash());
}

TEST(Snapshot, SingleByteFlipsAreRefusedWithTheWorldUnchanged) {
  Scene src;
  buildSmall(src);
  const Bytes snap = src.world.saveSnapshot();
  Scene target;
  buildSmall(target);
  simulate(target.world, 3);
  const Fingerprint before(target.world);
  // CRC-32 detects every error burst of at most 32 bits, so every single-byte change is
  // refused (no flip can remain valid under the checksum): every byte, two flips each.
  int refused = 0;
  for (std::size_t i = 0; i < snap.size(); ++i)
    for (std::uint8_t mask : {std::uint8_t(0x01), std::uint8_t(0xA5)}) {
      Bytes b = snap;
      b[i] ^= mask;
      EXPECT_THROW(target.world.restoreSnapshot(b), Error) << "byte " << i;
      ++refused;
    }
  EXPECT_EQ(refused, int(2 * snap.size()));
  EXPECT_TRUE(Fingerprint(target.world) == before);
}

// Changes behind the checksum (resealed, as the fuzz target does): 600 seeded corruptions of
// one to four bytes each (random values, or a byte's bit flipped) must each be refused with
// chimera::Error and the world unchanged, or be accepted as a world that saves back to the same
// bytes and steps to finite states. Neither can fail silently: a crash, another exception or a
// changed world fails the test.
TEST(Snapshot, ResealedCorruptionsAreRefusedOrGiveAValidWorld) {
  // The small scene's snapshot, and half of the tries on the fractured slab's (templates of
  // fragments, hull shapes).
  Scene src;
  buildSmall(src);
  const Bytes small = src.world.saveSnapshot();
  HybridWorld fractured;
  ASSERT_TRUE(buildFractured(fractured));
  const Bytes fragments = fractured.saveSnapshot();
  Scene target;
  buildSmall(target);
  const Fingerprint reference(target.world);
  Fingerprint before = reference;
  std::uint64_t state = 12345;
  auto next = [&state]() {  // SplitMix64
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  int refused = 0, accepted = 0;
  // CHIMERA_FUZZ_LONG=1 (the fuzz tests' convention) tries ten times as many.
  const int tries = std::getenv("CHIMERA_FUZZ_LONG") ? 6000 : 600;
  for (int t = 0; t < tries; ++t) {
    Bytes b = t % 2 ? fragments : small;
    const int changes = 1 + int(next() % 4);
    for (int c = 0; c < changes; ++c) {
      const std::size_t at = 16 + next() % (b.size() - 20);  // behind the header, before the CRC
      b[at] = next() % 2 ? std::uint8_t(next()) : std::uint8_t(b[at] ^ (1u << (next() % 8)));
    }
    reseal(b);
    try {
      target.world.restoreSnapshot(b);
    } catch (const Error&) {
      ++refused;
      ASSERT_TRUE(Fingerprint(target.world) == before) << "corruption " << t;
      continue;
    }
    ++accepted;
    const Bytes saved = target.world.saveSnapshot();
    HybridWorld again;
    again.restoreSnapshot(saved);
    EXPECT_EQ(again.saveSnapshot(), saved) << "corruption " << t;
    simulate(target.world, 3);
    for (BodyId id : target.world.bodies())
      ASSERT_TRUE(target.world.centerOfMass(id).allFinite()) << "corruption " << t;
    // Back to the reference world (a restore advances the structure version).
    target.world.restoreSnapshot(reference.bytes);
    before = Fingerprint(target.world);
    ASSERT_EQ(before.bytes, reference.bytes);
    ASSERT_EQ(before.hash, reference.hash);
  }
  std::printf("resealed corruptions: %d refused, %d accepted\n", refused, accepted);
  EXPECT_GT(refused, 0);
}

// The message names what was wrong: a changed magic, version or section tag, resealed so the
// checksum holds, and a broken checksum.
TEST(Snapshot, RefusalsNameTheSectionAndField) {
  Scene src;
  buildSmall(src);
  const Bytes snap = src.world.saveSnapshot();
  HybridWorld w;
  auto message = [&](Bytes b, bool resealed) {
    if (resealed) reseal(b);
    try {
      w.restoreSnapshot(b);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  Bytes b = snap;
  b[0] = 'X';
  EXPECT_NE(message(b, true).find("magic"), std::string::npos);
  b = snap;
  b[8] = 99;  // version
  EXPECT_NE(message(b, true).find("version"), std::string::npos);
  b = snap;
  b[16] = 'X';  // first section's tag
  const std::string tagMessage = message(b, true);
  EXPECT_NE(tagMessage.find("SETT"), std::string::npos) << tagMessage;
  EXPECT_NE(tagMessage.find("tag"), std::string::npos) << tagMessage;
  b = snap;
  b[b.size() / 2] ^= 1;
  EXPECT_NE(message(b, false).find("checksum"), std::string::npos);
  // fixedDt (the fifth float of SETT, after the 12 bytes of gravity) set to -1: the settings'
  // own check, named.
  b = snap;
  const std::size_t fixedDt = 16 + 4 + 8 + 12;
  const float minus = -1.0f;
  std::uint32_t bits;
  std::memcpy(&bits, &minus, 4);
  for (int i = 0; i < 4; ++i) b[fixedDt + std::size_t(i)] = std::uint8_t(bits >> (8 * i));
  const std::string dt = message(b, true);
  EXPECT_NE(dt.find("SETT"), std::string::npos) << dt;
  EXPECT_NE(dt.find("fixedDt"), std::string::npos) << dt;
  EXPECT_EQ(w.bodyCount(), 0u);
}

}  // namespace
}  // namespace chimera
