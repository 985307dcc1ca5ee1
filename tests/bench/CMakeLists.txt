# chimera_bench: Google Benchmark (Debian libbenchmark-dev) benchmarks of the particle solver
# against Bullet's soft body, and of the bridge when it provides bridge_bench.cpp.
find_package(benchmark REQUIRED)

add_executable(chimera_bench
  main.cpp
  lattice.cpp
  pbd_lattice_bench.cpp
  bullet_lattice_bench.cpp
  collision_bench.cpp)
target_link_libraries(chimera_bench PRIVATE chimera::pbd Chimera::Bullet benchmark::benchmark)
# Bridge benchmarks, owned by the bridge module; built only once both the file and a real
# (non-placeholder) bridge library exist.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bridge_bench.cpp AND TARGET chimera_bridge)
  get_target_property(_chimera_bridge_type chimera_bridge TYPE)
  if(NOT _chimera_bridge_type STREQUAL "INTERFACE_LIBRARY")
    target_sources(chimera_bench PRIVATE bridge_bench.cpp)
    target_link_libraries(chimera_bench PRIVATE chimera::bridge)
  endif()
endif()
# HybridWorld benchmarks, owned by the hybrid module.
if(TARGET chimera_hybrid)
  get_target_property(_chimera_hybrid_type chimera_hybrid TYPE)
  if(NOT _chimera_hybrid_type STREQUAL "INTERFACE_LIBRARY")
    target_sources(chimera_bench PRIVATE hybrid_bench.cpp)
    target_link_libraries(chimera_bench PRIVATE chimera::hybrid)
  endif()
endif()
chimera_target_options(chimera_bench)
# The benchmark code itself always at -O3 (the libraries follow the build type; tests/bench/run
# uses a Release build, so chimera::pbd is -O3 too).
target_compile_options(chimera_bench PRIVATE -O3)

# Keeps the benchmarks from rotting: every benchmark once, briefly, without the large sizes.
add_test(NAME chimera_bench_smoke
         COMMAND chimera_bench --benchmark_min_time=0.001
                 "--benchmark_filter=-/(32|100000)(/|$)")
set_tests_properties(chimera_bench_smoke PROPERTIES TIMEOUT 120 LABELS bench)
