// BM_PbdParticleCollisions: granular rain into a box, to show that particle-particle contact
// cost per particle stays flat as the count grows (the spatial hash, no O(n^2)).
//
// Scene: N particles of radius 2.5 cm, each its own group (a granular material such as sand or
// gravel, the case with the most inter-group contacts: particles of one group never collide
// with each other, so one particle per group is the worst case for the hash). They start in a
// jittered block 20 layers high, 1 cm apart, falling at 1 m/s just above the floor of a box made
// of static colliders (a ground plane and four wall boxes). The box footprint grows with N so
// the pile has the same height and density for every N: per particle, the work is the same.
// Setup runs 10 steps (1/6 s) so the lowest layers have landed and the rest is raining in
// on them; then each benchmark iteration is one world.step(1/60) with the default 10
// sub-steps, for a fixed 10 iterations, so every N measures the same 1/6 s of the same
// physical history (and /100000 stays within seconds).
//
// ns_per_particle_step is CPU time (as Google Benchmark's rate counters use) divided by
// particles x steps, so it is not inflated when the machine is shared. pairs_per_particle is
// the solver's candidate pairs per particle per step: the per-pair cost is time / pairs.

#include <benchmark/benchmark.h>
#include <chimera/pbd/particle_world.h>

#include <cmath>
#include <cstdint>
#include <ctime>
#include <random>

namespace chimera::bench {
namespace {

constexpr float kRadius = 0.025f;                // m
constexpr float kCell = 2.0f * kRadius + 0.01f;  // m: spawn spacing, 1 cm gap between spheres
constexpr int kLayers = 20;
constexpr float kDt = 1.0f / 60.0f;
constexpr int kWarmupSteps = 10;
constexpr int kTimedSteps = 10;

struct RainScene {
  pbd::ParticleWorld world;
  std::uint32_t particles = 0;
};

void buildRain(RainScene& scene, std::int64_t count) {
  // Columns per side so that count particles fill kLayers layers.
  const int side = static_cast<int>(
      std::ceil(std::sqrt(static_cast<double>(count) / static_cast<double>(kLayers))));
  const float width = static_cast<float>(side) * kCell;  // inner width of the box, m
  const float half = 0.5f * width;
  const float wallHeight = static_cast<float>(kLayers) * kCell + 0.5f;

  pbd::Material ground;
  ground.staticFriction = 0.6f;
  ground.kineticFriction = 0.5f;
  scene.world.addCollider(pbd::Collider::plane(pbd::Vec3::UnitY(), 0.0f, ground));
  const float t = 0.1f;  // wall half thickness, m
  for (int axis : {0, 2}) {
    for (float sign : {-1.0f, 1.0f}) {
      pbd::Vec3 h(half + 2.0f * t, wallHeight, half + 2.0f * t);
      h[axis] = t;
      pbd::Pose pose;
      pose.position = pbd::Vec3::Zero();
      pose.position[axis] = sign * (half + t);
      pose.position.y() = wallHeight;
      scene.world.addCollider(pbd::Collider::box(h, pose, ground));
    }
  }

  std::mt19937 rng(12345u);  // fixed seed: the same scene every run
  std::uniform_real_distribution<float> jitter(-0.004f, 0.004f);
  pbd::GroupDef def;
  def.particles.resize(1);
  def.material = ground;
  pbd::ParticleDef& p = def.particles[0];
  p.radius = kRadius;
  p.mass = 0.1f;
  p.velocity = pbd::Vec3(0.0f, -1.0f, 0.0f);
  std::int64_t added = 0;
  for (int layer = 0; added < count; ++layer) {
    for (int k = 0; k < side && added < count; ++k) {
      for (int i = 0; i < side && added < count; ++i, ++added) {
        p.position = pbd::Vec3(-half + (static_cast<float>(i) + 0.5f) * kCell + jitter(rng),
                               kRadius + 0.005f + static_cast<float>(layer) * kCell,
                               -half + (static_cast<float>(k) + 0.5f) * kCell + jitter(rng));
        scene.world.addGroup(def);
      }
    }
  }
  scene.particles = static_cast<std::uint32_t>(added);
}

void BM_PbdParticleCollisions(benchmark::State& state) {
  RainScene scene;
  buildRain(scene, state.range(0));
  for (int i = 0; i < kWarmupSteps; ++i) scene.world.step(kDt);

  double pairs = 0.0;
  double colliderContacts = 0.0;
  const std::clock_t start = std::clock();
  for (auto _ : state) {
    const pbd::StepReport& report = scene.world.step(kDt);
    pairs += report.particleContacts;
    colliderContacts += report.colliderContacts;
    benchmark::ClobberMemory();
  }
  const double elapsedNs = 1e9 * static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;

  const double n = scene.particles;
  const auto steps = static_cast<double>(state.iterations());
  state.counters["particles"] = n;
  state.counters["ns_per_particle_step"] = elapsedNs / (n * steps);
  state.counters["pairs_per_particle"] = pairs / (n * steps);
  state.counters["collider_contacts"] = colliderContacts / steps;
}

BENCHMARK(BM_PbdParticleCollisions)
    ->Arg(10000)
    ->Arg(100000)
    ->Iterations(kTimedSteps)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chimera::bench
