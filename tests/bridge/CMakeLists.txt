# Tests of chimera::bridge: conversions on neutral types, and the Bullet translation.
add_executable(chimera_bridge_tests
  test_sampling.cpp
  test_sampling_surface.cpp
  test_conversion.cpp
  test_bullet_translation.cpp
  test_fragments.cpp
  test_prefracture.cpp
  test_skinning.cpp
  test_bad_input.cpp
  test_world_cluster.cpp)
target_link_libraries(chimera_bridge_tests PRIVATE chimera::bridge GTest::gtest_main)
chimera_target_options(chimera_bridge_tests)
gtest_discover_tests(chimera_bridge_tests DISCOVERY_TIMEOUT 60)
