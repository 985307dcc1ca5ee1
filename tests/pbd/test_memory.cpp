// ParticleWorld::memoryUsage: what it reports against the heap the world really holds (glibc's
// mallinfo2, or ASan's allocator statistics under ASan), and how it grows with the particles.
#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>

#include "pbd_fixtures.h"

#if defined(__SANITIZE_ADDRESS__)
#define CHIMERA_HEAP_VIA_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define CHIMERA_HEAP_VIA_ASAN 1
#endif
#endif

#if defined(CHIMERA_HEAP_VIA_ASAN)
#include <sanitizer/allocator_interface.h>
#else
#include <malloc.h>
#endif

namespace chimera::pbd {
namespace {

// Bytes of heap in use by the whole process: small chunks and mmapped ones.
std::size_t liveHeapBytes() {
#if defined(CHIMERA_HEAP_VIA_ASAN)
  return __sanitizer_get_current_allocated_bytes();
#else
  const struct mallinfo2 m = mallinfo2();
  return m.uordblks + m.hblkhd;
#endif
}

// `n` grains (one particle per group, the most groups and contact pairs per particle) in a block
// 10 layers high just above the ground, spaced 1 cm apart: they land within a few steps.
void addGrains(ParticleWorld& world, int n) {
  GroupDef grain;
  grain.particles.resize(1);
  grain.particles[0].radius = 0.02f;
  grain.particles[0].mass = 0.01f;
  const int side = 1 + static_cast<int>(std::sqrt(static_cast<double>(n) / 10.0));
  for (int i = 0; i < n; ++i) {
    const int x = i % side, z = (i / side) % side, y = i / (side * side);
    grain.particles[0].position =
        Vec3(0.05f * float(x), 0.03f + 0.05f * float(y), 0.05f * float(z));
    world.addGroup(grain);
  }
}

// Every per-particle attribute (src/README.md, "Data layout"): positions x, xPrev, xHome,
// corrections corr and contactCorr, velocities v and vSub, the step's start xStart; mass, w and
// radius; owner and rigidOf; the hash flag and the fit and pinned flags (one byte).
constexpr std::size_t kParticleAttributes =
    8 * sizeof(Vec3) + 3 * sizeof(float) + 2 * sizeof(std::uint32_t) + 2;

TEST(Memory, UsageIsTheHeapTheWorldHolds) {
  // Grains, rigid clusters and a hanging lattice (distance constraints and the sweep's copy):
  // every kind of array is in use, contacts included.
  const std::size_t before = liveHeapBytes();
  std::size_t held = 0;
  MemoryUsage u;
  {
    auto world = std::make_unique<ParticleWorld>();
    world->addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
    addGrains(*world, 3000);
    for (int k = 0; k < 20; ++k)
      world->addGroup(test::cube(3, 0.05f, Vec3(3.0f + 0.4f * float(k), 0.3f, 0.0f), 1.0f, 1.0f));
    world->addGroup(test::hangingLattice(8, 0.1f, Vec3(-2.0f, 2.0f, 0.0f)));
    for (int s = 0; s < 20; ++s) world->step(1.0f / 60.0f);
    held = liveHeapBytes() - before;
    u = world->memoryUsage();
  }
  std::printf("[ memory ] held %zu bytes, counted %zu (%.2f %%)\n", held, u.total(),
              100.0 * double(u.total()) / double(held));
  ASSERT_GT(u.particles, 0u);
  ASSERT_GT(u.constraints, 0u);
  ASSERT_GT(u.contacts, 0u);
  ASSERT_GT(u.other, 0u);
  // It counts nothing the world does not hold (the world is all that was allocated since
  // `before`; the group definitions were freed).
  EXPECT_LE(u.total(), held);
  // And misses little: what it leaves out is the world's own records (ParticleWorld::Impl, a
  // few kB), malloc's 8-16 bytes of header per allocation (~100 arrays) and the page rounding of
  // the mmapped ones (< 4 kB each, a few of them): 5 % of the ~5.5 MB held here plus 64 kB
  // (measured: 99.0 % counted).
  EXPECT_GE(double(u.total()), 0.95 * double(held) - 65536.0)
      << "held " << held << " bytes, counted " << u.total();
}

TEST(Memory, ARestingPileOfRigidClustersHoldsLittleMoreThanItsParticles) {
  // 27 rigid clusters of 125 particles (3375) dropped in a 3 x 3 x 3 stack onto the ground and
  // settled: the layout of the settled mixed pile of tests/bench ("Scale"), without the boxes.
  ParticleWorld world;
  world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
  for (int k = 0; k < 27; ++k)
    world.addGroup(test::cube(
        5, 0.05f,
        Vec3(0.52f * float(k % 3), 0.3f + 0.55f * float(k / 9), 0.52f * float((k / 3) % 3)), 1.0f,
        1.0f));
  for (int s = 0; s < 120; ++s) world.step(1.0f / 60.0f);
  const double n = double(world.particleCount());
  const MemoryUsage u = world.memoryUsage();
  std::printf(
      "[ memory ] %.1f bytes per particle (particles %.1f, constraints %.1f, contacts %.1f)\n",
      double(u.total()) / n, double(u.particles) / n, double(u.constraints) / n,
      double(u.contacts) / n);
  // Measured: 280.2 bytes per particle (particles 143.2 of it: the arrays hold 4096 for 3375;
  // contacts 114.1), and 319.5 with the library before step scratch stopped doubling and the
  // per-particle `invMassBase` and hash bucket went (src/README.md, "Memory"). The bound sits
  // between the two: 20 bytes of room for a change in the contacts a pile keeps (0.26 contact
  // records of 76 bytes per particle), less than what a return to doubling would add.
  EXPECT_LE(double(u.total()) / n, 300.0);
}

TEST(Memory, GrowsWithTheParticles) {
  MemoryUsage small, large;
  for (int n : {1000, 4000}) {
    ParticleWorld world;
    world.addCollider(Collider::plane(Vec3::UnitY(), 0.0f));
    addGrains(world, n);
    for (int s = 0; s < 10; ++s) world.step(1.0f / 60.0f);
    const MemoryUsage u = world.memoryUsage();
    // Each attribute array holds at least one entry per particle, and growth by doubling leaves
    // at most twice that.
    EXPECT_GE(u.particles, std::size_t(n) * kParticleAttributes) << n << " particles";
    EXPECT_LE(u.particles, 2 * std::size_t(n) * kParticleAttributes) << n << " particles";
    EXPECT_GT(u.contacts, 0u) << "the grains touch each other and the ground";
    (n == 1000 ? small : large) = u;
  }
  EXPECT_GT(large.particles, small.particles);
  EXPECT_GT(large.contacts, small.contacts);
  EXPECT_GT(large.constraints, small.constraints);  // one group record per grain
  EXPECT_GT(large.total(), small.total());
}

}  // namespace
}  // namespace chimera::pbd
