// Bridge benchmarks: the cost of a switch beside the cost of simulating what was switched.
//
// BM_RigidToCluster/N and BM_ClusterToRigid/N convert a 1 m box sampled with about N particles
// (template built once, outside the timing, as the hybrid world shares it); BM_ClusterStep/N is
// one full world.step(1/60) with 10 sub-steps of that same cluster (one rigid shape-matching
// cluster) resting on a ground plane. Target: each conversion costs less than one step, so a
// switch never makes a frame hitch.

#include <benchmark/benchmark.h>
#include <chimera/bridge/bridge.h>

#include <cmath>
#include <vector>

namespace chimera::bench {
namespace {

using bridge::ClusterTemplate;
using bridge::RigidState;
using bridge::ShapeDesc;
using pbd::Vec3;

struct Body {
  std::shared_ptr<const ClusterTemplate> cluster;
  RigidState state;
};

// A 1 m cube whose lattice has about n particles (cbrt(n) per axis), resting on y = 0.
Body cube(int n) {
  const ShapeDesc box = ShapeDesc::box(Vec3::Constant(0.5f));
  bridge::ClusterSettings settings;
  settings.particleRadius = 0.5f / std::cbrt(float(n));
  Body b;
  b.state.mass = 10.0f;
  b.state.inertia = bridge::bulletLocalInertia(box, b.state.mass);
  b.state.position = Vec3(0.0f, 0.5f + settings.particleRadius, 0.0f);
  b.state.orientation = pbd::Quat(Eigen::AngleAxisf(0.3f, Vec3(0, 1, 0)));
  b.state.linearVelocity = Vec3(0.5f, 0.0f, 0.2f);
  b.state.angularVelocity = Vec3(0.0f, 1.0f, 0.0f);
  b.cluster = bridge::buildClusterTemplate(box, b.state.massProperties(), settings);
  return b;
}

void BM_RigidToCluster(benchmark::State& state) {
  const Body b = cube(int(state.range(0)));
  for (auto _ : state) {
    pbd::GroupDef g = bridge::rigidToCluster(*b.cluster, b.state);
    benchmark::DoNotOptimize(g.particles.data());
  }
  state.counters["particles"] = double(b.cluster->size());
}
BENCHMARK(BM_RigidToCluster)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_ClusterToRigid(benchmark::State& state) {
  const Body b = cube(int(state.range(0)));
  const pbd::GroupDef g = bridge::rigidToCluster(*b.cluster, b.state);
  std::vector<Vec3> x, v;
  for (const auto& p : g.particles) {
    x.push_back(p.position);
    v.push_back(p.velocity);
  }
  bridge::FitOptions o;
  // Warm start from the last frame's orientation, as the hybrid world has it (0.05 rad away).
  o.warmStart =
      (pbd::Quat(Eigen::AngleAxisf(0.05f, Vec3(1, 0, 0))) * b.state.orientation).normalized();
  for (auto _ : state) {
    bridge::RigidConversion r = bridge::clusterToRigid(*b.cluster, x, v, o);
    benchmark::DoNotOptimize(r.state.angularVelocity.data());
  }
  state.counters["particles"] = double(b.cluster->size());
}
BENCHMARK(BM_ClusterToRigid)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_ClusterStep(benchmark::State& state) {
  const Body b = cube(int(state.range(0)));
  pbd::WorldSettings ws;
  ws.substeps = 10;
  pbd::ParticleWorld world(ws);
  world.addCollider(pbd::Collider::plane(Vec3::UnitY(), 0.0f));
  RigidState resting = b.state;
  resting.linearVelocity.setZero();
  resting.angularVelocity.setZero();
  world.addGroup(bridge::rigidToCluster(*b.cluster, resting));
  for (auto _ : state) world.step(1.0f / 60.0f);
  state.counters["particles"] = double(b.cluster->size());
  // The particle world's heap bytes (every array's capacity) per particle.
  state.counters["bytes_per_particle"] =
      double(world.memoryUsage().total()) / double(world.particleCount());
}
BENCHMARK(BM_ClusterStep)->Arg(1000)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace chimera::bench
