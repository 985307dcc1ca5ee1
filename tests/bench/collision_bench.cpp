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

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <random>
#include <string>
#include <vector>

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

void runCollisions(benchmark::State& state, std::int64_t count, int threads) {
  RainScene scene{pbd::ParticleWorld([threads] {
    pbd::WorldSettings s;
    s.threads = threads;
    return s;
  }())};
  buildRain(scene, count);
  for (int i = 0; i < kWarmupSteps; ++i) scene.world.step(kDt);

  double pairs = 0.0;
  double colliderContacts = 0.0;
  const std::clock_t start = std::clock();
  const auto wallStart = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const pbd::StepReport& report = scene.world.step(kDt);
    pairs += report.particleContacts;
    colliderContacts += report.colliderContacts;
    benchmark::ClobberMemory();
  }
  const double elapsedNs = 1e9 * static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  const double wallNs =
      std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - wallStart)
          .count();

  const double n = scene.particles;
  const auto steps = static_cast<double>(state.iterations());
  state.counters["particles"] = n;
  state.counters["ns_per_particle_step"] = elapsedNs / (n * steps);
  state.counters["wall_ns_per_particle_step"] = wallNs / (n * steps);
  state.counters["pairs_per_particle"] = pairs / (n * steps);
  state.counters["collider_contacts"] = colliderContacts / steps;
  // The particle world's heap bytes (every array's capacity) per particle.
  state.counters["bytes_per_particle"] = double(scene.world.memoryUsage().total()) / n;
}

void BM_PbdParticleCollisions(benchmark::State& state) {
  runCollisions(state, state.range(0), 1);
}

// BM_PlainXpbdRain: the baseline of issue 13, the least a particle solver must do for the same
// rain. Written here, independent of chimera::pbd: the same particles (positions from the same
// generator, radius, mass, 1 m/s downward), the same box (the floor and the inner faces of the
// four walls as half-spaces), the same 10 warm-up and 10 timed steps of 1/60 s with 10
// sub-steps. Candidate pairs once per step from a uniform grid (cell 2 r + margin, counting
// sort by cell, the 13 forward neighbour cells), with the solver's margin 2 |v|max dt + 2 |g|
// dt^2 + 1 cm; per sub-step: predict, one Gauss-Seidel sweep over the candidate pairs
// (C = |xa - xb| - 2 r >= 0, equal masses: half each), the five walls, v = (x - x_prev) / h.
// No friction, no restitution, no pre-stabilisation, no energy guard, no groups.
struct PlainRain {
  std::vector<float> px, py, pz, vx, vy, vz, ox, oy, oz;  // SoA positions, velocities, x_prev
  std::vector<std::uint32_t> cellOf, cellStart, order, pairA, pairB;
  float half = 0.0f;
  std::uint32_t n = 0;
  std::vector<std::array<int, 3>> forward;  // (dx, dy, dz) of the cells after a cell's own

  explicit PlainRain(std::int64_t count) {
    // The generator and loops of buildRain: the same scene (buildRain's two jitters are
    // arguments of one call, whose evaluation order C++ leaves open, so x and z may swap).
    const int side = static_cast<int>(
        std::ceil(std::sqrt(static_cast<double>(count) / static_cast<double>(kLayers))));
    half = 0.5f * static_cast<float>(side) * kCell;
    std::mt19937 rng(12345u);
    std::uniform_real_distribution<float> jitter(-0.004f, 0.004f);
    std::int64_t added = 0;
    for (int layer = 0; added < count; ++layer)
      for (int k = 0; k < side && added < count; ++k)
        for (int i = 0; i < side && added < count; ++i, ++added) {
          const float jx = jitter(rng);
          const float jz = jitter(rng);
          px.push_back(-half + (static_cast<float>(i) + 0.5f) * kCell + jx);
          py.push_back(kRadius + 0.005f + static_cast<float>(layer) * kCell);
          pz.push_back(-half + (static_cast<float>(k) + 0.5f) * kCell + jz);
          vx.push_back(0.0f);
          vy.push_back(-1.0f);
          vz.push_back(0.0f);
        }
    n = static_cast<std::uint32_t>(added);
    for (int dy = 0; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz)
        for (int dx = -1; dx <= 1; ++dx)
          if (dy > 0 || dz > 0 || (dz == 0 && dx > 0)) forward.push_back({dx, dy, dz});
    ox = px;
    oy = py;
    oz = pz;
  }

  void findPairs(float dt) {
    float v2 = 0.0f;
    for (std::uint32_t i = 0; i < n; ++i)
      v2 = std::max(v2, vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
    const float travel = (std::sqrt(v2) + 9.81f * dt) * dt;
    const float cutoff = 2.0f * kRadius + 0.01f + 2.0f * travel;
    const float inv = 1.0f / cutoff;
    // Cells over the box: x, z in [-half, half], y from 0 up to the highest particle.
    float top = 0.0f;
    for (std::uint32_t i = 0; i < n; ++i) top = std::max(top, py[i]);
    const int nx = static_cast<int>(2.0f * half * inv) + 3, nz = nx;
    const int ny = static_cast<int>(top * inv) + 3;
    auto cellIndex = [&](std::uint32_t i) {
      const int cx = std::clamp(static_cast<int>((px[i] + half) * inv) + 1, 0, nx - 1);
      const int cy = std::clamp(static_cast<int>(py[i] * inv) + 1, 0, ny - 1);
      const int cz = std::clamp(static_cast<int>((pz[i] + half) * inv) + 1, 0, nz - 1);
      return static_cast<std::uint32_t>((cy * nz + cz) * nx + cx);
    };
    const std::uint32_t cells = static_cast<std::uint32_t>(nx * ny * nz);
    cellStart.assign(cells + 1, 0);
    cellOf.resize(n);
    order.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) ++cellStart[(cellOf[i] = cellIndex(i)) + 1];
    for (std::uint32_t c = 0; c < cells; ++c) cellStart[c + 1] += cellStart[c];
    for (std::uint32_t i = 0; i < n; ++i) order[cellStart[cellOf[i]]++] = i;
    for (std::uint32_t c = cells; c > 0; --c) cellStart[c] = cellStart[c - 1];
    cellStart[0] = 0;
    pairA.clear();
    pairB.clear();
    const float cut2 = cutoff * cutoff;
    for (int cy = 0; cy < ny; ++cy)
      for (int cz = 0; cz < nz; ++cz)
        for (int cx = 0; cx < nx; ++cx) {
          const std::uint32_t c = static_cast<std::uint32_t>((cy * nz + cz) * nx + cx);
          for (std::uint32_t s = cellStart[c]; s < cellStart[c + 1]; ++s) {
            const std::uint32_t a = order[s];
            // The cell itself (later entries), then the 13 neighbours with a larger index.
            for (std::uint32_t t = s + 1; t < cellStart[c + 1]; ++t) test(a, order[t], cut2);
            for (const auto& o : forward) {
              const int bx = cx + o[0], by = cy + o[1], bz = cz + o[2];
              if (bx < 0 || bx >= nx || by >= ny || bz < 0 || bz >= nz) continue;
              const std::uint32_t b = static_cast<std::uint32_t>((by * nz + bz) * nx + bx);
              for (std::uint32_t t = cellStart[b]; t < cellStart[b + 1]; ++t)
                test(a, order[t], cut2);
            }
          }
        }
  }

  void test(std::uint32_t a, std::uint32_t o, float cut2) {
    const float dx = px[a] - px[o], dy = py[a] - py[o], dz = pz[a] - pz[o];
    if (dx * dx + dy * dy + dz * dz < cut2) {
      pairA.push_back(a);
      pairB.push_back(o);
    }
  }

  void step(float dt, int substeps) {
    findPairs(dt);
    const float h = dt / static_cast<float>(substeps), invH = 1.0f / h;
    const float dg = -9.81f * h;
    const float lo = -half + kRadius, hi = half - kRadius, floor = kRadius;
    const float d0 = 2.0f * kRadius, d02 = d0 * d0;
    for (int s = 0; s < substeps; ++s) {
      for (std::uint32_t i = 0; i < n; ++i) {
        ox[i] = px[i];
        oy[i] = py[i];
        oz[i] = pz[i];
        vy[i] += dg;
        px[i] += h * vx[i];
        py[i] += h * vy[i];
        pz[i] += h * vz[i];
      }
      for (std::size_t k = 0; k < pairA.size(); ++k) {
        const std::uint32_t a = pairA[k], b = pairB[k];
        const float dx = px[a] - px[b], dy = py[a] - py[b], dz = pz[a] - pz[b];
        const float l2 = dx * dx + dy * dy + dz * dz;
        if (l2 >= d02 || l2 <= 1e-24f) continue;
        const float len = std::sqrt(l2);
        const float f = 0.5f * (d0 - len) / len;
        px[a] += f * dx;
        py[a] += f * dy;
        pz[a] += f * dz;
        px[b] -= f * dx;
        py[b] -= f * dy;
        pz[b] -= f * dz;
      }
      for (std::uint32_t i = 0; i < n; ++i) {
        py[i] = std::max(py[i], floor);
        px[i] = std::clamp(px[i], lo, hi);
        pz[i] = std::clamp(pz[i], lo, hi);
        vx[i] = (px[i] - ox[i]) * invH;
        vy[i] = (py[i] - oy[i]) * invH;
        vz[i] = (pz[i] - oz[i]) * invH;
      }
    }
  }
};

void BM_PlainXpbdRain(benchmark::State& state) {
  PlainRain rain(state.range(0));
  for (int i = 0; i < kWarmupSteps; ++i) rain.step(kDt, 10);
  double pairs = 0.0;
  const std::clock_t start = std::clock();
  for (auto _ : state) {
    rain.step(kDt, 10);
    pairs += static_cast<double>(rain.pairA.size());
    benchmark::ClobberMemory();
  }
  const double elapsedNs = 1e9 * static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  const double n = rain.n;
  const auto steps = static_cast<double>(state.iterations());
  float low = 1e9f;
  for (std::uint32_t i = 0; i < rain.n; ++i) low = std::min(low, rain.py[i]);
  state.counters["particles"] = n;
  state.counters["ns_per_particle_step"] = elapsedNs / (n * steps);
  state.counters["pairs_per_particle"] = pairs / (n * steps);
  state.counters["lowest_y"] = low;  // >= r: the floor holds (a sanity check of the baseline)
}

BENCHMARK(BM_PlainXpbdRain)
    ->Arg(10000)
    ->Arg(100000)
    ->Iterations(kTimedSteps)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_PbdParticleCollisions)
    ->Arg(10000)
    ->Arg(100000)
    ->Iterations(kTimedSteps)
    ->Unit(benchmark::kMillisecond);

// BM_PbdParticleCollisions/100000/threads:T (issue 13, point 5): the same rain on T threads of
// the world's pool, side by side; wall time (UseRealTime and wall_ns_per_particle_step: the
// CPU-time counter sums every thread's time, so it cannot show a speed-up).
const bool kThreadedRains = [] {
  for (int t : {1, 2})
    benchmark::RegisterBenchmark(
        ("BM_PbdParticleCollisions/100000/threads:" + std::to_string(t)).c_str(),
        [t](benchmark::State& state) { runCollisions(state, 100000, t); })
        ->Iterations(kTimedSteps)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace chimera::bench
