// After warm-up, a HybridWorld step of a steady scene (clusters resting on rigid boxes, which
// rest on the ground) allocates nothing: counted by replacing the global operator new in this
// test executable only (its own binary for that reason). Skipped under ASan, whose allocator
// owns operator new.
#include "../common/allocation_counter.h"
#include "hybrid_fixtures.h"

namespace chimera::test {
namespace {

TEST(NoAllocation, SteadyHybridSceneStepsAllocateNothing) {
#if defined(__SANITIZE_ADDRESS__)
  GTEST_SKIP() << "operator new belongs to ASan in this build";
#endif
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
  const long before = chimera::test::allocations.load();
  std::uint32_t proxies = 0;
  for (int s = 0; s < 60; ++s) proxies = std::max(proxies, w.step().proxies);
  const long during = chimera::test::allocations.load() - before;
  std::printf("hybrid steady state: %ld allocations in 60 steps, %u proxies\n", during, proxies);
  EXPECT_EQ(during, 0);
  EXPECT_EQ(proxies, 2u);
}

}  // namespace
}  // namespace chimera::test
