// The demo scenes (one scenes library for demos, tests and benchmarks) stepped in each
// representation: what a step of the same scene costs as all rigid, all particles and hybrid.
#include <benchmark/benchmark.h>

#include <array>

#include "scene_world.h"

namespace {

constexpr std::array<const char*, 3> kScenes = {"drop", "wall", "pile"};

// Arguments: scene index, mode (0 rigid, 1 particles, 2 hybrid).
void BM_Scene(benchmark::State& state) {
  using namespace chimera::scenes;
  const Scene scene = loadBundledScene(kScenes[state.range(0)]);
  const Mode mode = kAllModes[state.range(1)];
  SceneWorld world(scene, mode);
  for (int i = 0; i < 30; ++i) world.step();  // into the interesting part, buffers warm
  for (auto _ : state) world.step();
  const Measures m = world.measure();
  state.counters["particles"] = m.particles;
  state.counters["bodies"] = m.bodies;
  state.SetLabel(std::string(kScenes[state.range(0)]) + "/" + toString(mode));
}
BENCHMARK(BM_Scene)
    ->ArgsProduct({{0, 1, 2}, {0, 1, 2}})
    ->Iterations(60)
    ->Unit(benchmark::kMillisecond);

}  // namespace
