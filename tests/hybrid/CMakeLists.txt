# Tests of chimera::hybrid: HybridWorld against plain Bullet, switching, coupling, policies,
# determinism and bad input.
add_executable(chimera_hybrid_tests
  test_rigid_parity.cpp
  test_switching.cpp
  test_coupling.cpp
  test_policies.cpp
  test_prefracture.cpp
  test_debris.cpp
  test_determinism.cpp
  test_bad_input.cpp
  test_energy.cpp
  test_settings.cpp
  test_write_back.cpp
  test_ropes.cpp
  test_ids.cpp
  test_spatial_queries.cpp
  test_collision_filtering.cpp
  test_kinematic.cpp
  test_ccd.cpp
  test_joints.cpp
  test_contact_events.cpp
  test_debug_draw.cpp
  test_snapshot.cpp
  test_pair_cache.cpp)
target_link_libraries(chimera_hybrid_tests PRIVATE chimera::hybrid GTest::gtest_main)
# test_pair_cache.cpp tests an internal class of the module (hybrid/source/pair_cache.h).
target_include_directories(chimera_hybrid_tests PRIVATE ${PROJECT_SOURCE_DIR}/hybrid/source)
chimera_target_options(chimera_hybrid_tests)
gtest_discover_tests(chimera_hybrid_tests DISCOVERY_TIMEOUT 60)

# Counts allocations by replacing the global operator new: its own executable.
add_executable(chimera_hybrid_alloc_tests test_no_allocation.cpp)
target_link_libraries(chimera_hybrid_alloc_tests PRIVATE chimera::hybrid GTest::gtest_main)
chimera_target_options(chimera_hybrid_alloc_tests)
gtest_discover_tests(chimera_hybrid_alloc_tests DISCOVERY_TIMEOUT 60)
