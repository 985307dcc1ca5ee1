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

#include <cstdint>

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

void BM_PbdDistanceLattice(benchmark::State& state) {
  const int r = static_cast<int>(state.range(0));
  const Lattice lattice = makeLattice(r, kSpacing, pbd::Vec3(0.0f, 1.0f, 0.0f));
  pbd::WorldSettings settings;
  settings.substeps = kSubsteps;
  pbd::ParticleWorld world(settings);
  const pbd::GroupHandle group = world.addGroup(latticeGroup(lattice));

  for (auto _ : state) {
    const pbd::StepReport& report = world.step(kDt);
    benchmark::DoNotOptimize(&report);
    benchmark::ClobberMemory();
  }

  if (world.isQuarantined(group)) state.SkipWithError("lattice went non-finite (quarantined)");
  const auto constraints = static_cast<double>(lattice.links.size());
  state.counters["particles"] = static_cast<double>(lattice.positions.size());
  state.counters["constraints"] = constraints;
  state.counters["mean_strain"] = meanStrain(lattice, world.positions(group));
  state.counters["proj_per_s"] =
      benchmark::Counter(constraints * kSubsteps, benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_PbdDistanceLattice)->Arg(20)->Arg(32)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace chimera::bench
