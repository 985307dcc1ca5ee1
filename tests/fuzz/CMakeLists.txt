# Hardening tests: limits (chimera/hybrid/limits.h and the scene loader), property-based API
# fuzzing (seeded sequences of HybridWorld calls, sharded), and the libFuzzer entry functions
# replayed on the seed corpus and saved regressions. With CHIMERA_FUZZ_LIBFUZZER=ON (set by
# tests/fuzz/run in its clang build) the libFuzzer executables fuzz_<target> are built too.

# The entry functions and the API driver, shared by the tests and the fuzzers.
add_library(chimera_fuzz_entries STATIC api_driver.cpp fuzz_hybrid_world.cpp fuzz_bridge.cpp
  fuzz_snapshot.cpp)
target_link_libraries(chimera_fuzz_entries PUBLIC chimera::hybrid)
chimera_target_options(chimera_fuzz_entries)
if(CHIMERA_BUILD_DEMOS)
  # The scene loader lives in demos/ (chimera_scenes, defined after tests/: linked by name).
  target_sources(chimera_fuzz_entries PRIVATE fuzz_scene_loader.cpp)
  target_link_libraries(chimera_fuzz_entries PUBLIC chimera_scenes)
endif()

if(CHIMERA_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_executable(chimera_fuzz_tests test_limits.cpp test_api_properties.cpp test_found_bugs.cpp)
  if(CHIMERA_BUILD_DEMOS)
    target_sources(chimera_fuzz_tests PRIVATE test_scene_limits.cpp test_regressions.cpp)
  endif()
  target_link_libraries(chimera_fuzz_tests PRIVATE chimera_fuzz_entries GTest::gtest_main)
  target_compile_definitions(chimera_fuzz_tests PRIVATE
    CHIMERA_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  chimera_target_options(chimera_fuzz_tests)
  gtest_discover_tests(chimera_fuzz_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endif()

option(CHIMERA_FUZZ_LIBFUZZER "Build the libFuzzer targets (clang; see tests/fuzz/run)" OFF)
if(CHIMERA_FUZZ_LIBFUZZER)
  set(targets hybrid_world bridge snapshot)
  if(CHIMERA_BUILD_DEMOS)
    list(APPEND targets scene_loader)
  endif()
  foreach(t IN LISTS targets)
    add_executable(fuzz_${t} fuzz_main.cpp)
    target_compile_definitions(fuzz_${t} PRIVATE CHIMERA_FUZZ_TARGET=${t})
    target_link_libraries(fuzz_${t} PRIVATE chimera_fuzz_entries)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    chimera_target_options(fuzz_${t})
  endforeach()
endif()
