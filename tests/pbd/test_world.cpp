// The world as a container: stable handles, adding and removing groups between steps,
// queries, determinism, and quarantine of state that turns non-finite.
#include <gtest/gtest.h>

#include <cstring>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

using test::cube;

GroupDef single(const Vec3& x, const Vec3& v = Vec3::Zero(), float m = 1.0f) {
  GroupDef def;
  ParticleDef p;
  p.position = x;
  p.velocity = v;
  p.mass = m;
  def.particles.push_back(p);
  return def;
}

TEST(Handles, StayValidAcrossOtherRemovalsAndGoStaleWhenRemoved) {
  ParticleWorld world;
  const GroupHandle a = world.addGroup(single(Vec3(0, 0, 0)));
  const GroupHandle b = world.addGroup(cube(2, 0.05f, Vec3(1, 0, 0)));
  const GroupHandle c = world.addGroup(single(Vec3(2, 0, 0)));
  world.removeGroup(b);
  EXPECT_TRUE(world.contains(a));
  EXPECT_FALSE(world.contains(b));
  EXPECT_TRUE(world.contains(c));
  EXPECT_EQ(world.positions(c)[0], Vec3(2, 0, 0));  // c's particles moved down, c still finds them
  EXPECT_EQ(world.particleCount(), 2u);
  // The freed slot is reused with a new generation: the old handle stays stale.
  const GroupHandle d = world.addGroup(single(Vec3(3, 0, 0)));
  EXPECT_EQ(d.index, b.index);
  EXPECT_NE(d.generation, b.generation);
  EXPECT_FALSE(world.contains(b));
  EXPECT_THROW(world.positions(b), Error);
  EXPECT_THROW(world.removeGroup(b), Error);
  EXPECT_FALSE(world.contains(GroupHandle{}));
  EXPECT_EQ(world.groups(), (std::vector<GroupHandle>{a, c, d}));
}

TEST(Handles, ConstraintsOfLaterGroupsSurviveTheRemovalOfEarlierOnes) {
  // The pendulum in the second group must keep swinging correctly after the first is removed.
  ParticleWorld world;
  const GroupHandle first = world.addGroup(cube(3, 0.05f, Vec3(5, 0, 0)));
  GroupDef pendulum;
  ParticleDef pivot;
  pivot.pinned = true;
  ParticleDef bob;
  bob.position = Vec3(1, 0, 0);
  pendulum.particles = {pivot, bob};
  pendulum.distances.push_back({0, 1, 1.0f});
  pendulum.shapeMatches.push_back({{0, 1}, 0.1f});
  const GroupHandle g = world.addGroup(pendulum);
  world.step(1.0f / 60.0f);
  world.removeGroup(first);
  for (int s = 0; s < 30; ++s) world.step(1.0f / 60.0f);
  EXPECT_NEAR((world.positions(g)[1] - world.positions(g)[0]).norm(), 1.0f, 1e-4f);
  EXPECT_EQ(world.positions(g)[0], Vec3::Zero());  // pinned
}

// Group i of a scene that uses every kind of constraint (distances, volumes, attachments,
// general constraints, rigid and soft shape matching), piled so that the groups touch.
GroupDef mixedGroup(int i) {
  const Vec3 centre(0.02f * float(i % 3), 0.2f + 0.25f * float(i), 0.01f * float(i % 2));
  GroupDef def = cube(3, 0.05f, centre, 1.0f + 0.1f * float(i), i % 2 ? 0.5f : 1.0f,
                      Vec3(0.1f * float(i % 3), 0, 0), Vec3(0, 0.3f * float(i), 0));
  if (i % 2) {
    def.distances.push_back({0, 26, -1.0f, DistanceKind::Equal, 1e-4f});
    def.volumes.push_back({{0, 1, 3, 9}});
    def.generals.push_back({{4, 13},
                            [](std::span<const Vec3> x, std::span<Vec3> grad) {
                              const Vec3 d = x[0] - x[1];  // |x4 - x13| >= 0.1
                              const float len = d.norm();
                              grad[0] = d / len;
                              grad[1] = -d / len;
                              return len - 0.1f;
                            },
                            true});
  }
  if (i % 3 == 2) def.attachments.push_back({0, centre + Vec3(-0.05f, -0.05f, -0.05f), 1e-3f});
  return def;
}

// Removal is deferred to one compaction pass (group_storage.cpp). What it leaves must be the
// world in which the removed groups never were: the same arrays in the same order, so the same
// bits step after step, with every kind of constraint and a proxy attachment behind the holes.
TEST(Removal, BatchedCompactionLeavesTheWorldWithoutTheRemovedGroups) {
  auto setup = [](ParticleWorld& w) {
    w.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, Material{0.5f, 0.4f, 0.3f}));
    RigidProxyDef box;
    box.shapes.push_back(Collider::box(Vec3::Constant(0.1f), Pose{}));
    box.mass = 2.0f;
    box.inertia = Vec3::Constant(2.0f * 0.02f / 3.0f);
    box.pose.position = Vec3(0.6f, 0.1f, 0);
    return w.addRigidProxy(box);
  };
  // The pendulum on the proxy: group 6, after every hole.
  auto hang = [](ParticleWorld& w, ProxyHandle p) {
    const GroupHandle g = w.addGroup(single(Vec3(0.6f, 0.4f, 0)));
    w.attachToProxy(g, 0, p, Vec3(0, 0.2f, 0), 0.0f);
    return g;
  };
  const float dt = 1.0f / 60.0f;
  // a: six groups, three of them removed (two at once, one after an add) before any step.
  ParticleWorld a;
  const ProxyHandle pa = setup(a);
  std::vector<GroupHandle> ga;
  for (int i = 0; i < 6; ++i) ga.push_back(a.addGroup(mixedGroup(i)));
  a.removeGroup(ga[1]);
  a.removeGroup(ga[3]);
  EXPECT_EQ(a.particleCount(), 4u * 27u);  // the removed groups leave every query at once
  EXPECT_EQ(a.groups(), (std::vector<GroupHandle>{ga[0], ga[2], ga[4], ga[5]}));
  const GroupHandle hangA = hang(a, pa);
  a.removeGroup(ga[4]);
  // b: the same world without them.
  ParticleWorld b;
  const ProxyHandle pb = setup(b);
  std::vector<GroupHandle> gb;
  for (int i : {0, 2, 5}) gb.push_back(b.addGroup(mixedGroup(i)));
  const GroupHandle hangB = hang(b, pb);
  ASSERT_EQ(a.particleCount(), b.particleCount());
  const std::vector<GroupHandle> liveA{ga[0], ga[2], ga[5], hangA};
  EXPECT_EQ(a.groups(), liveA);
  const std::vector<GroupHandle> liveB{gb[0], gb[1], gb[2], hangB};
  auto same = [&](const char* when) {
    for (std::size_t k = 0; k < liveA.size(); ++k) {
      const auto xa = a.positions(liveA[k]), xb = b.positions(liveB[k]);
      const auto va = a.velocities(liveA[k]), vb = b.velocities(liveB[k]);
      ASSERT_EQ(xa.size(), xb.size());
      EXPECT_EQ(std::memcmp(xa.data(), xb.data(), xa.size() * sizeof(Vec3)), 0) << when << k;
      EXPECT_EQ(std::memcmp(va.data(), vb.data(), va.size() * sizeof(Vec3)), 0) << when << k;
    }
    EXPECT_EQ(a.rigidProxyPose(pa).position, b.rigidProxyPose(pb).position) << when;
  };
  for (int s = 0; s < 60; ++s) {
    a.step(dt);
    b.step(dt);
  }
  same("after 60 steps: group ");

  // Mid-run: several removals compacted together give the bits of removing them one by one
  // (compact() after each is what the eager removal did).
  a.removeGroup(liveA[0]);
  a.removeGroup(liveA[2]);
  b.removeGroup(liveB[0]);
  b.compact();
  b.removeGroup(liveB[2]);
  b.compact();
  for (int s = 0; s < 60; ++s) {
    a.step(dt);
    b.step(dt);
  }
  for (std::size_t k : {1u, 3u}) {
    const auto xa = a.positions(liveA[k]), xb = b.positions(liveB[k]);
    EXPECT_EQ(std::memcmp(xa.data(), xb.data(), xa.size() * sizeof(Vec3)), 0) << k;
  }
  EXPECT_THROW(a.positions(liveA[0]), Error);
  EXPECT_EQ(a.particleCount(), 28u);
}

TEST(Queries, MatchTheirDefinitions) {
  ParticleWorld world;
  GroupDef def;
  ParticleDef p0, p1;
  p0.position = Vec3(0, 0, 0);
  p0.velocity = Vec3(1, 0, 0);
  p0.mass = 1.0f;
  p1.position = Vec3(0, 1, 0);
  p1.velocity = Vec3(-1, 0, 0);
  p1.mass = 3.0f;
  p1.radius = 0.2f;
  def.particles = {p0, p1};
  const GroupHandle g = world.addGroup(def);
  EXPECT_FLOAT_EQ(world.mass(g), 4.0f);
  EXPECT_TRUE(world.centerOfMass(g).isApprox(Vec3(0, 0.75f, 0)));
  EXPECT_TRUE(world.linearMomentum(g).isApprox(Vec3(-2, 0, 0)));
  // L about the origin: r1 x m1 v1 = (0,1,0) x (-3,0,0) = (0,0,3).
  EXPECT_TRUE(world.angularMomentum(g, Vec3::Zero()).isApprox(Vec3(0, 0, 3)));
  EXPECT_FLOAT_EQ(world.kineticEnergy(g), 0.5f * 1 + 0.5f * 3);
  const Aabb box = world.bounds(g);
  EXPECT_TRUE(box.min.isApprox(Vec3(-0.2f, -0.05f, -0.2f)));
  EXPECT_TRUE(box.max.isApprox(Vec3(0.2f, 1.2f, 0.2f)));
}

// Same inputs, same binary: bit-identical state, step after step.
TEST(Determinism, TwoRunsAreBitIdentical) {
  auto run = [] {
    ParticleWorld world;
    world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, Material{0.5f, 0.4f, 0.3f}));
    for (int i = 0; i < 4; ++i)
      world.addGroup(cube(3, 0.05f, Vec3(0.07f * i, 0.3f + 0.35f * i, 0.03f * i), 1.0f,
                          i % 2 ? 0.5f : 1.0f, Vec3(0.2f, 0, 0), Vec3(0.5f * i, 1, 0)));
    std::vector<Vec3> trace;
    for (int s = 0; s < 120; ++s) {
      world.step(1.0f / 60.0f);
      for (GroupHandle g : world.groups())
        for (const Vec3& x : world.positions(g)) trace.push_back(x);
    }
    return trace;
  };
  const std::vector<Vec3> a = run(), b = run();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)), 0);
}

TEST(Quarantine, NonFiniteStateIsRestoredReportedAndFrozen) {
  ParticleWorld world;
  const GroupHandle healthy = world.addGroup(single(Vec3(5, 0, 0)));
  GroupDef bad = single(Vec3(0, 0, 0));
  // A user constraint that turns NaN: the step must not throw nor spread it.
  bad.generals.push_back({{0}, [](std::span<const Vec3>, std::span<Vec3> grad) {
                            grad[0] = Vec3(1, 0, 0);
                            return std::numeric_limits<float>::quiet_NaN();
                          }});
  const GroupHandle sick = world.addGroup(bad);
  const StepReport& r = world.step(1.0f / 60.0f);
  ASSERT_EQ(r.quarantined.size(), 1u);
  EXPECT_EQ(r.quarantined[0], sick);
  EXPECT_TRUE(world.isQuarantined(sick));
  EXPECT_EQ(world.positions(sick)[0], Vec3(0, 0, 0));  // restored to the step's start
  EXPECT_EQ(world.velocities(sick)[0], Vec3::Zero());
  EXPECT_FALSE(world.isQuarantined(healthy));
  EXPECT_LT(world.positions(healthy)[0].y(), 0.0f);  // the rest of the world went on
  world.step(1.0f / 60.0f);                          // frozen: stays put
  EXPECT_EQ(world.positions(sick)[0], Vec3(0, 0, 0));
}

TEST(CoincidentParticles, OfDifferentGroupsSeparateWithoutNaN) {
  WorldSettings s;
  s.gravity = Vec3::Zero();
  ParticleWorld world(s);
  const GroupHandle a = world.addGroup(single(Vec3(0, 0, 0)));
  const GroupHandle b = world.addGroup(single(Vec3(0, 0, 0)));
  for (int i = 0; i < 10; ++i) world.step(1.0f / 60.0f);
  EXPECT_TRUE(world.positions(a)[0].allFinite() && world.positions(b)[0].allFinite());
  EXPECT_NEAR((world.positions(a)[0] - world.positions(b)[0]).norm(), 0.1f, 1e-4f);
  EXPECT_LT(world.kineticEnergy(a) + world.kineticEnergy(b), 1e-8f);  // no energy gained
}

}  // namespace
}  // namespace chimera::pbd
