// BM_PbdDistanceLattice: Chimera's XPBD solver on the lattice of lattice.h.
//
// One group holds the whole lattice; every link is a hard (compliance 0) equality distance
// constraint. WorldSettings::substeps = 10 gives 10 sub-steps x 1 iteration per step, i.e. ten
// projections of every constraint per step, the count Bullet gets from piterations = 10 (see
// bullet_lattice_bench.cpp). Collisions are off for the group, as Bullet's soft body has no
// self-collision by default and there is nothing else in either world.
//
// One benchmark iteration = one world.step(1/60). The world keeps running across iterations
// (the lattice swings and sags under gravity from its four pinned corners), as in a game loop.
// The counter mean_strain (mean |length - rest| / rest of all links after the run, not timed)
// shows that the run stayed physical: a few tenths of a percent for a hanging lattice, as
// Bullet's; tens of percent means the solver went unstable and the timing is of chaos.

#include <benchmark/benchmark.h>
#include <chimera/pbd/particle_world.h>

#include <chrono>
#include <cstdint>
#include <string>

#include "lattice.h"

namespace chimera::bench {
namespace {

constexpr float kSpacing = 0.1f;  // m
constexpr float kDt = 1.0f / 60.0f;
constexpr int kSubsteps = 10;

pbd::GroupDef latticeGroup(const Lattice& lattice) {
  pbd::GroupDef def;
  def.particles.reserve(lattice.positions.size());
  for (const pbd::Vec3& x : lattice.positions) {
    pbd::ParticleDef p;
    p.position = x;
    p.mass = 1.0f;
    p.radius = 0.25f * kSpacing;
    def.particles.push_back(p);
  }
  for (std::uint32_t i : lattice.pinned) def.particles[i].pinned = true;
  def.distances.reserve(lattice.links.size());
  for (const LatticeLink& l : lattice.links) {
    pbd::DistanceDef d;
    d.a = l.a;
    d.b = l.b;
    d.compliance = 0.0f;  // hard, like Bullet's kLST = 1
    def.distances.push_back(d);
  }
  def.collideWithGroups = false;
  def.collideWithColliders = false;
  return def;
}

// One thread unless `threads` > 1 (WorldSettings::threads: the built-in pool).
void runLattice(benchmark::State& state, int r, int threads) {
  const Lattice lattice = makeLattice(r, kSpacing, pbd::Vec3(0.0f, 1.0f, 0.0f));
  pbd::WorldSettings settings;
  settings.substeps = kSubsteps;
  settings.threads = threads;
  pbd::ParticleWorld world(settings);
  const pbd::GroupHandle group = world.addGroup(latticeGroup(lattice));

  const auto wallStart = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const pbd::StepReport& report = world.step(kDt);
    benchmark::DoNotOptimize(&report);
    benchmark::ClobberMemory();
  }
  const double wallSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wallStart).count();

  if (world.isQuarantined(group)) state.SkipWithError("lattice went non-finite (quarantined)");
  const auto constraints = static_cast<double>(lattice.links.size());
  state.counters["particles"] = static_cast<double>(lattice.positions.size());
  state.counters["constraints"] = constraints;
  state.counters["mean_strain"] = meanStrain(lattice, world.positions(group));
  state.counters["proj_per_s"] =
      benchmark::Counter(constraints * kSubsteps, benchmark::Counter::kIsIterationInvariantRate);
  // Projections per second of wall time, measured here (whatever clock the rate above uses).
  state.counters["wall_proj_per_s"] =
      constraints * kSubsteps * static_cast<double>(state.iterations()) / wallSeconds;
  // The particle world's heap bytes (every array's capacity) per particle.
  state.counters["bytes_per_particle"] =
      static_cast<double>(world.memoryUsage().total()) / static_cast<double>(world.particleCount());
}

void BM_PbdDistanceLattice(benchmark::State& state) {
  runLattice(state, static_cast<int>(state.range(0)), 1);
}

BENCHMARK(BM_PbdDistanceLattice)->Arg(20)->Arg(32)->Unit(benchmark::kMillisecond);

// BM_PbdDistanceLattice/R/threads:T (issue 13, point 5): the same lattice stepped on T threads
// of the world's pool, wall time (UseRealTime: Google Benchmark's CPU time is the calling
// thread's only, so it would hide the workers), proj_per_s per wall second. /threads:1 and
// /threads:2 run side by side, so their ratio is the speed-up within one run.
const bool kThreadedLattices = [] {
  for (int r : {20, 32})
    for (int t : {1, 2})
      benchmark::RegisterBenchmark(
          ("BM_PbdDistanceLattice/" + std::to_string(r) + "/threads:" + std::to_string(t)).c_str(),
          [r, t](benchmark::State& state) { runLattice(state, r, t); })
          ->UseRealTime()
          ->Unit(benchmark::kMillisecond);
  return true;
}();

}  // namespace
}  // namespace chimera::bench
