// Threads (src/README.md, "Threads"): the step's state after every step is bit-identical for 1,
// 2 and 8 threads of the built-in pool and for a game's job system that runs the chunks in a
// different order, on scenes that take every parallel path (a lattice's coloured sweep cut into
// chunks, small groups packed whole, shape matching per group, rigid clusters' predict, the
// chunked candidate search and its merge). Exact equality is the point: no tolerance.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cstdint>
#include <random>
#include <vector>

#include "pbd_fixtures.h"

namespace chimera::pbd {
namespace {

// FNV-1a over the bits of every live particle's position and velocity.
std::uint64_t stateHash(const ParticleWorld& w) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&h](float f) {
    h ^= std::bit_cast<std::uint32_t>(f);
    h *= 1099511628211ull;
  };
  for (GroupHandle g : w.groups()) {
    for (const Vec3& x : w.positions(g)) mix(x.x()), mix(x.y()), mix(x.z());
    for (const Vec3& v : w.velocities(g)) mix(v.x()), mix(v.y()), mix(v.z());
  }
  return h;
}

// A hanging 20^3 lattice (tests/pbd/pbd_fixtures.h), given a swirl so it swings: one group of
// 76,860 links, so every colour run is cut into several chunks, and 8000 particles, more than
// one chunk of the copies.
void lattice(ParticleWorld& w) {
  GroupDef def = test::hangingLattice(20, 0.1f, Vec3(0, 1, 0));
  for (ParticleDef& p : def.particles)
    p.velocity = Vec3(0.3f * (p.position.y() - 1.0f), 0.0f, -0.2f * p.position.x());
  def.collideWithColliders = false;
  w.addGroup(def);
}

// 2500 grains (one group each) raining into a box: more than one chunk of the pair search.
void rain(ParticleWorld& w) {
  constexpr float radius = 0.025f, cell = 0.06f;
  constexpr int side = 25;
  const float half = 0.5f * side * cell;
  const Material m{0.6f, 0.5f, 0.2f};
  w.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, m));
  for (int axis : {0, 2})
    for (float sign : {-1.0f, 1.0f}) {
      Vec3 h(half + 0.2f, 1.0f, half + 0.2f);
      h[axis] = 0.1f;
      Pose pose;
      pose.position = Vec3(0, 1.0f, 0);
      pose.position[axis] = sign * (half + 0.1f);
      w.addCollider(Collider::box(h, pose, m));
    }
  std::mt19937 rng(7u);
  std::uniform_real_distribution<float> jitter(-0.004f, 0.004f);
  GroupDef def;
  def.particles.resize(1);
  def.material = m;
  def.particles[0].radius = radius;
  def.particles[0].mass = 0.1f;
  def.particles[0].velocity = Vec3(0, -1, 0);
  for (int layer = 0; layer < 4; ++layer)
    for (int k = 0; k < side; ++k)
      for (int i = 0; i < side; ++i) {
        def.particles[0].position =
            Vec3(-half + (i + 0.5f) * cell + jitter(rng), radius + 0.005f + layer * cell,
                 -half + (k + 0.5f) * cell + jitter(rng));
        w.addGroup(def);
      }
}

// 48 shape-matched cubes (rigid and soft, 27 particles each) dropped in a loose pile onto a
// plane, with 24 small cloths (4 x 4 particles, links) falling among them: shape matching and
// rigid-cluster predict in chunks of groups, small groups' links packed whole into ranges.
void clusters(ParticleWorld& w) {
  w.addCollider(Collider::plane(Vec3::UnitY(), 0.0f, Material{0.6f, 0.5f, 0.3f}));
  for (int k = 0; k < 48; ++k) {
    const Vec3 c(0.35f * (k % 4) + 0.02f * (k / 16), 0.2f + 0.32f * (k / 4 % 4) + 0.3f * (k / 16),
                 0.35f * (k / 16));
    w.addGroup(test::cube(3, 0.05f, c, 1.0f, k % 3 == 0 ? 0.6f : 1.0f, Vec3(0, -0.5f, 0),
                          Vec3(0.1f * (k % 5), 0.2f, 0)));
  }
  for (int k = 0; k < 24; ++k) {
    GroupDef cloth;
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 4; ++i) {
        ParticleDef p;
        p.position = Vec3(0.3f * (k % 6) + 0.08f * i, 2.5f + 0.2f * (k / 6), 0.08f * j + 0.1f);
        p.radius = 0.03f;
        p.mass = 0.05f;
        cloth.particles.push_back(p);
        const auto a = static_cast<std::uint32_t>(i + 4 * j);
        if (i) cloth.distances.push_back({a - 1, a});
        if (j) cloth.distances.push_back({a - 4, a});
      }
    w.addGroup(cloth);
  }
}

// A game's job system that runs the chunks on the calling thread in reverse order, counting
// what it was given: the pool runs them in whatever order its threads take them.
struct ReverseJobs final : JobSystem {
  std::uint32_t calls = 0, largest = 0;
  void run(std::uint32_t count, ChunkTask task) override {
    ++calls;
    largest = std::max(largest, count);
    for (std::uint32_t c = count; c-- > 0;) task(c);
  }
};

std::vector<std::uint64_t> hashes(void (*build)(ParticleWorld&), int steps, int threads,
                                  JobSystem* jobs = nullptr) {
  WorldSettings s;
  s.threads = threads;
  ParticleWorld w(s);
  if (jobs) w.setJobSystem(jobs);
  build(w);
  std::vector<std::uint64_t> out;
  for (int k = 0; k < steps; ++k) {
    w.step(1.0f / 60.0f);
    out.push_back(stateHash(w));
  }
  return out;
}

void expectSameForAnyThreads(void (*build)(ParticleWorld&), int steps) {
  const std::vector<std::uint64_t> one = hashes(build, steps, 1);
  for (int threads : {2, 8}) {
    const std::vector<std::uint64_t> many = hashes(build, steps, threads);
    for (int k = 0; k < steps; ++k) ASSERT_EQ(one[k], many[k]) << threads << " threads, step " << k;
  }
  ReverseJobs jobs;
  const std::vector<std::uint64_t> hooked = hashes(build, steps, 1, &jobs);
  for (int k = 0; k < steps; ++k) ASSERT_EQ(one[k], hooked[k]) << "job system, step " << k;
  // The scene did go through the job system, with loops of more than one chunk.
  EXPECT_GT(jobs.calls, 0u);
  EXPECT_GT(jobs.largest, 1u);
}

TEST(Threads, LatticeIsBitIdenticalFor1_2And8ThreadsAndAJobSystem) {
  expectSameForAnyThreads(lattice, 30);
}

TEST(Threads, RainIsBitIdenticalFor1_2And8ThreadsAndAJobSystem) {
  expectSameForAnyThreads(rain, 20);
}

TEST(Threads, ClustersAreBitIdenticalFor1_2And8ThreadsAndAJobSystem) {
  expectSameForAnyThreads(clusters, 40);
}

// The scenes move: a hash that never changed would make the comparisons above vacuous.
TEST(Threads, TheScenesMove) {
  for (auto build : {lattice, rain, clusters}) {
    const std::vector<std::uint64_t> h = hashes(build, 3, 2);
    EXPECT_NE(h[0], h[1]);
    EXPECT_NE(h[1], h[2]);
  }
}

TEST(Threads, ParallelForCoversTheRangeInFixedChunks) {
  ThreadPool pool(4);
  std::vector<std::atomic<int>> seen(1000);
  std::vector<std::atomic<std::uint32_t>> chunkEnd(1000);
  for (int round = 0; round < 50; ++round) {  // repeated: a race would show in some round
    for (auto& s : seen) s.store(0);
    parallelFor(&pool, 3, 1000, 7, [&](std::uint32_t b, std::uint32_t e) {
      chunkEnd[b].store(e);
      for (std::uint32_t i = b; i < e; ++i) seen[i].fetch_add(1);
    });
    for (std::uint32_t i = 0; i < 1000; ++i) ASSERT_EQ(seen[i].load(), i >= 3 ? 1 : 0) << i;
    for (std::uint32_t b = 3; b < 1000; b += 7)
      ASSERT_EQ(chunkEnd[b].load(), std::min(b + 7, 1000u));
  }
}

TEST(Threads, ABadThreadCountIsRefused) {
  for (int threads : {0, -1, 257}) {
    WorldSettings s;
    s.threads = threads;
    try {
      ParticleWorld w(s);
      ADD_FAILURE() << "threads " << threads << " accepted";
    } catch (const chimera::Error& e) {
      EXPECT_NE(std::string(e.what()).find("WorldSettings.threads"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(std::to_string(threads)), std::string::npos);
    }
    EXPECT_THROW(ThreadPool pool(threads), chimera::Error);
  }
}

}  // namespace
}  // namespace chimera::pbd
