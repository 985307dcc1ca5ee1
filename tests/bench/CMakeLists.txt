# chimera_bench: Google Benchmark (Debian libbenchmark-dev) benchmarks of the particle solver
# against Bullet's soft body, of the bridge's conversions and of HybridWorld against Bullet.
find_package(benchmark REQUIRED)

add_executable(chimera_bench
  main.cpp
  lattice.cpp
  pbd_lattice_bench.cpp
  bullet_lattice_bench.cpp
  collision_bench.cpp
  bridge_bench.cpp
  hybrid_bench.cpp)
target_link_libraries(chimera_bench PRIVATE chimera::pbd chimera::bridge chimera::hybrid
                                            Chimera::Bullet benchmark::benchmark)
# The demo scenes, when the demos (and their scenes library) are built.
if(CHIMERA_BUILD_DEMOS)
  target_sources(chimera_bench PRIVATE scene_bench.cpp)
  target_link_libraries(chimera_bench PRIVATE chimera::scenes)
endif()
chimera_target_options(chimera_bench)
# The benchmark code itself always at -O3 (the libraries follow the build type; tests/bench/run
# uses a Release build, so chimera::pbd is -O3 too).
target_compile_options(chimera_bench PRIVATE -O3)

# Keeps the benchmarks from rotting: every benchmark once, briefly, without the large sizes
# (the switch storm at 100 bodies, not 1000; not the 10,000-body piles, minutes of settling).
add_test(NAME chimera_bench_smoke
         COMMAND chimera_bench --benchmark_min_time=0.001
                 "--benchmark_filter=-(/(32|100000)(/|$)|BM_SwitchStorm/1000/|BM_(BulletPlain|HybridAllRigid|HybridMixed|HybridAllRigidPaired)/10000/)")
set_tests_properties(chimera_bench_smoke PROPERTIES TIMEOUT 120 LABELS bench)
