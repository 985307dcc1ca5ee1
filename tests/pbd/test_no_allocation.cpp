// After warm-up, a step allocates nothing: every heap allocation of this executable (malloc,
// calloc, realloc, aligned allocators, operator new) is counted by tests/common/
// allocation_counter.h, which is why it is a binary of its own. Under ASan it counts through
// ASan's allocation hooks, so the test runs there too.
#include <gtest/gtest.h>

#include "../common/allocation_counter.h"
#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

TEST(NoAllocation, SteadyStateStepsAllocateNothing) {
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, Material{0.6f, 0.5f, 0.2f}));
  world.addCollider(
      Collider::box(Vec3(0.2f, 0.1f, 0.2f), Pose{Vec3(1, 0.1f, 0), Quat::Identity()}));
  for (int i = 0; i < 3; ++i)
    world.addGroup(
        test::cube(3, 0.05f, Vec3(0.05f * i, 0.2f + 0.35f * i, 0), 1.0f, i == 1 ? 0.5f : 1.0f));
  GroupDef rope;
  for (int i = 0; i < 6; ++i) {
    ParticleDef p;
    p.position = Vec3(1, 1.0f - 0.1f * i, 0);
    p.pinned = i == 0;
    rope.particles.push_back(p);
    if (i) rope.distances.push_back({std::uint32_t(i - 1), std::uint32_t(i)});
  }
  world.addGroup(rope);
  RigidProxyDef body;
  body.shapes.push_back(Collider::sphere(0.2f, Vec3::Zero()));
  body.pose.position = Vec3(-1, 0.2f, 0);
  const ProxyHandle proxy = world.addRigidProxy(body);
  // Warm-up: the cubes land and settle (3 s), so contact buffers reach their steady size.
  for (int s = 0; s < 180; ++s) world.step(1.0f / 60.0f);
  const long before = chimera::test::allocations.load();
  for (int s = 0; s < 60; ++s) {
    world.setRigidProxyState(proxy, body.pose, Vec3::Zero(), Vec3::Zero());
    world.step(1.0f / 60.0f);
  }
  EXPECT_EQ(chimera::test::allocations.load() - before, 0)
      << "counted by " << chimera::test::kCountingMethod;
}

// The same with two threads of the built-in pool, on a scene whose loops run in several chunks
// (a 16^3 lattice's coloured sweep and copies, 48 resting cubes' shape matching and predict, a
// pair search over 5000 particles): dispatching a loop to the pool allocates nothing either.
TEST(NoAllocation, SteadyStepsWithTwoThreadsAllocateNothing) {
  WorldSettings settings;
  settings.threads = 2;
  ParticleWorld world(settings);
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, Material{0.6f, 0.5f, 0.2f}));
  for (int k = 0; k < 48; ++k)
    world.addGroup(test::cube(3, 0.05f, Vec3(0.4f * (k % 8), 0.155f, 0.4f * (k / 8)), 1.0f,
                              k % 2 ? 1.0f : 0.7f));
  world.addGroup(test::hangingLattice(16, 0.1f, Vec3(0, 3, 0)));
  ASSERT_NE(world.jobSystem(), nullptr);
  for (int s = 0; s < 180; ++s) world.step(1.0f / 60.0f);
  const long before = chimera::test::allocations.load();
  for (int s = 0; s < 60; ++s) world.step(1.0f / 60.0f);
  EXPECT_EQ(chimera::test::allocations.load() - before, 0)
      << "counted by " << chimera::test::kCountingMethod;
}

}  // namespace
}  // namespace chimera::pbd
