// After warm-up, a HybridWorld step of a steady scene (clusters resting on rigid boxes, which
// rest on the ground) allocates nothing: not through malloc, calloc, realloc, the aligned
// allocators or operator new (tests/common/allocation_counter.h counts every entry point of
// this executable, its own binary for that reason; under ASan through ASan's allocation hooks,
// so it runs there too), and not through Bullet's btAlignedAlloc (a counting allocator
// installed before the world is built). The counter is tested first: it must see each kind.
#define CHIMERA_COUNT_BULLET_ALLOCATIONS
#include "../common/allocation_counter.h"
#include "hybrid_fixtures.h"

#include <btBulletDynamicsCommon.h>

#include <array>
#include <cstdlib>
#include <memory>
#include <vector>

namespace chimera::test {
namespace {

// Allocations `f` makes (each stores its pointer in a volatile, so none can be elided).
template <class F>
long allocationsOf(F&& f) {
  const long before = allocations.load();
  f();
  return allocations.load() - before;
}

// 120 steps of warm-up (buffers reach their size, contacts settle), then 60 steps that must
// allocate nothing, through the heap or through Bullet's allocator.
void expectSteadyStepsAllocateNothing(HybridWorld& w) {
  simulate(w, 120);
  const long before = chimera::test::allocations.load();
  const long bulletSteady = bulletAllocations.load();
  simulate(w, 60);
  EXPECT_EQ(chimera::test::allocations.load() - before, 0);
  EXPECT_EQ(bulletAllocations.load() - bulletSteady, 0);
}

TEST(NoAllocation, TheCounterSeesEveryAllocator) {
  installCountingBulletAllocator();
  static void* volatile sink;
  EXPECT_EQ(allocationsOf([] {
              sink = std::malloc(24);
              std::free(sink);
            }),
            1)
      << kCountingMethod;
  EXPECT_EQ(allocationsOf([] {
              sink = std::calloc(3, 8);
              std::free(sink);
            }),
            1);
  EXPECT_GE(allocationsOf([] {
              sink = std::malloc(8);
              sink = std::realloc(sink, 4096);
              std::free(sink);
            }),
            2);
  EXPECT_EQ(allocationsOf([] {
              void* p = nullptr;
              if (posix_memalign(&p, 64, 256) == 0) sink = p;
              std::free(p);
            }),
            1);
  EXPECT_EQ(allocationsOf([] {
              sink = std::aligned_alloc(64, 256);
              std::free(sink);
            }),
            1);
  EXPECT_EQ(allocationsOf([] {
              int* p = new int(3);
              sink = p;
              delete p;
            }),
            1);
  EXPECT_GE(allocationsOf([] {
              std::vector<double> v(100);
              sink = v.data();
            }),
            1);
  EXPECT_GE(allocationsOf([] {
              auto p = std::make_unique<std::array<float, 64>>();
              sink = p.get();
            }),
            1);
  // Bullet: an object array that grows allocates through btAlignedAlloc.
  const long bullet = bulletAllocations.load();
  EXPECT_GE(allocationsOf([] {
              btAlignedObjectArray<btVector3> a;
              a.resize(100);
              sink = &a[0];
            }),
            1);
  EXPECT_EQ(bulletAllocations.load() - bullet, 1);
}

TEST(NoAllocation, SteadyHybridSceneStepsAllocateNothing) {
  installCountingBulletAllocator();  // before the world: Bullet allocates from its first call
  const long bulletBefore = bulletAllocations.load();
  HybridWorld w;
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int k = 0; k < 2; ++k) {
    const float x = 1.5f * float(k);
    w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f + 4.0f * float(k), Vec3(x, 0.3f, 0)));
    w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(x, 0.82f, 0), Representation::Particles));
  }
  // A rigid box far from every cluster: it has no proxy (or a parked one) and costs nothing.
  w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f, Vec3(5, 0.3f, 0)));
  simulate(w, 120);  // warm-up: buffers reach their size, contacts settle
  EXPECT_GT(bulletAllocations.load(), bulletBefore) << "Bullet's allocator is not being counted";
  const long before = chimera::test::allocations.load();
  const long bulletSteady = bulletAllocations.load();
  std::uint32_t proxies = 0;
  std::size_t contacts = 0;  // contact events: the storage of HybridStepReport::contacts
  for (int s = 0; s < 60; ++s) {
    const HybridStepReport& r = w.step();
    proxies = std::max(proxies, r.proxies);
    contacts = std::min(contacts == 0 ? r.contacts.size() : contacts, r.contacts.size());
  }
  const long during = chimera::test::allocations.load() - before;
  const long bulletDuring = bulletAllocations.load() - bulletSteady;
  std::printf(
      "hybrid steady state: %ld allocations (%ld by Bullet) in 60 steps, %u proxies, "
      "counted by %s\n",
      during, bulletDuring, proxies, kCountingMethod);
  EXPECT_EQ(during, 0);
  EXPECT_EQ(bulletDuring, 0);
  EXPECT_EQ(proxies, 2u);
  // Every steady step had contact events (clusters on boxes, boxes and clusters on the ground).
  EXPECT_GE(contacts, 4u);
}

// The same with two particle threads (HybridSettings::particles.threads) and enough clusters for
// the particle step's loops to run in several chunks (24 clusters: shape matching in chunks of 16
// groups, the pair search in chunks of 1024 particles): the pool allocates nothing either.
TEST(NoAllocation, SteadyHybridSceneWithTwoParticleThreadsAllocatesNothing) {
  installCountingBulletAllocator();
  HybridSettings settings;
  settings.particles.threads = 2;
  HybridWorld w(settings);
  w.addStaticPlane(Vec3::UnitY(), 0.0f);
  for (int k = 0; k < 2; ++k) {
    const float x = 1.5f * float(k);
    w.createBody(boxDef(Vec3::Constant(0.3f), 1.0f + 4.0f * float(k), Vec3(x, 0.3f, 0)));
    w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f, Vec3(x, 0.82f, 0), Representation::Particles));
  }
  for (int k = 0; k < 22; ++k)
    w.createBody(boxDef(Vec3::Constant(0.2f), 2.0f,
                        Vec3(0.6f * float(k % 11), 0.22f, 2.0f + float(k / 11)),
                        Representation::Particles));
  expectSteadyStepsAllocateNothing(w);
}

// Joints in both worlds: a pendulum chain whose top body is rigid (a Bullet constraint to the
// world) and, separately, a rigid body joined to a cluster (a particle-world joint through the
// rigid body's proxy) and a cluster hung from the world. Steady steps (no switch) allocate
// nothing.
TEST(NoAllocation, JointedBodiesStepWithoutAllocating) {
  installCountingBulletAllocator();
  HybridWorld w;
  const BodyId top = w.createBody(boxDef(Vec3(0.05f, 0.2f, 0.05f), 1.0f, Vec3(0.1f, 2.78f, 0)));
  JointDef hang;
  hang.bodyA = top;
  hang.anchorA = Vec3(0, 0.22f, 0);
  hang.anchorB = Vec3(0.1f, 3.0f, 0);
  w.addJoint(hang);
  const BodyId rigid = w.createBody(boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(2, 2, 0)));
  const BodyId cluster = w.createBody(
      boxDef(Vec3::Constant(0.1f), 1.0f, Vec3(2, 1.76f, 0), Representation::Particles));
  JointDef pair;
  pair.kind = JointKind::Hinge;
  pair.bodyA = rigid;
  pair.bodyB = cluster;
  pair.anchorA = Vec3(0, -0.12f, 0);
  pair.anchorB = Vec3(0, 0.12f, 0);
  w.addJoint(pair);
  JointDef up;
  up.bodyA = rigid;
  up.anchorA = Vec3(0, 0.12f, 0);
  up.anchorB = Vec3(2, 2.12f, 0);
  w.addJoint(up);
  expectSteadyStepsAllocateNothing(w);
}

// Debris (ClusterSettings::smallFragments = Debris): the corner of a spinning pre-fractured
// brick tears off as debris (the fracture's step allocates: new bodies, groups); the steps while
// the debris flies and the step that removes it after its lifetime (1 s) allocate nothing
// (DebrisReport is counters only).
TEST(NoAllocation, DebrisFlightAndRemovalAllocateNothing) {
  installCountingBulletAllocator();
  HybridWorld w;
  BodyDef d = boxDef(Vec3(0.3f, 0.15f, 0.15f), 3.0f, Vec3(0, 10, 0), Representation::Particles);
  d.cluster.model = bridge::ClusterModel::DistanceNetwork;
  d.cluster.breakable = true;
  d.cluster.breakForce = 1000.0f;
  d.cluster.preFracture.seeds = {Vec3(0.3f, 0.15f, 0.15f), Vec3::Zero()};
  d.cluster.preFracture.weakening = 1e-3f;
  d.cluster.minFragmentParticles = 12;
  d.cluster.smallFragments = bridge::SmallFragments::Debris;
  d.cluster.debrisLifetime = 1.0f;
  d.policies.fracture.enabled = true;
  d.angularVelocity = Vec3(0, 0, 15.0f);
  w.createBody(d);
  int fractured = -1;
  for (int s = 0; s < 30 && fractured < 0; ++s)
    if (!w.step().fractures.empty()) fractured = s;
  ASSERT_GE(fractured, 0);
  ASSERT_EQ(w.debrisGroups().size(), 1u);
  simulate(w, 5);  // warm-up of the new layout
  const long before = chimera::test::allocations.load();
  const long bulletSteady = bulletAllocations.load();
  std::uint32_t removed = 0;
  for (int s = 0; s < 60; ++s) removed += w.step().debris.removedPieces;
  EXPECT_EQ(removed, 1u);
  EXPECT_TRUE(w.debrisGroups().empty());
  EXPECT_EQ(chimera::test::allocations.load() - before, 0);
  EXPECT_EQ(bulletAllocations.load() - bulletSteady, 0);
}

}  // namespace
}  // namespace chimera::test
