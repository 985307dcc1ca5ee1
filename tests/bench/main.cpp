// chimera_bench: Google Benchmark's main. The benchmarks register themselves, one concept per
// file: pbd_lattice_bench.cpp, bullet_lattice_bench.cpp, collision_bench.cpp (and
// bridge_bench.cpp when the bridge module provides it).

#include <benchmark/benchmark.h>

BENCHMARK_MAIN();
