find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module; each test file is one concept.
add_executable(chimera_pbd_tests
  pbd/test_projections.cpp
  pbd/test_world.cpp
  pbd/test_constraints.cpp
  pbd/test_contacts.cpp
  pbd/test_contact_summaries.cpp
  pbd/test_bad_input.cpp
  pbd/test_proxies.cpp
  pbd/test_triangle_mesh.cpp
  pbd/test_energy.cpp
  pbd/test_body_joints.cpp
  pbd/test_threads.cpp
  pbd/test_memory.cpp)
target_link_libraries(chimera_pbd_tests PRIVATE chimera::pbd GTest::gtest_main)
chimera_target_options(chimera_pbd_tests)
gtest_discover_tests(chimera_pbd_tests DISCOVERY_TIMEOUT 60)

# Its own binary: it replaces the global operator new to count allocations.
add_executable(chimera_pbd_alloc_tests pbd/test_no_allocation.cpp)
target_link_libraries(chimera_pbd_alloc_tests PRIVATE chimera::pbd GTest::gtest_main)
chimera_target_options(chimera_pbd_alloc_tests)
gtest_discover_tests(chimera_pbd_alloc_tests DISCOVERY_TIMEOUT 60)

add_subdirectory(bridge)
add_subdirectory(hybrid)
if(CHIMERA_BUILD_DEMOS)
  add_subdirectory(demos)
  add_subdirectory(determinism)
  add_subdirectory(soak)
endif()
if(CHIMERA_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
add_subdirectory(install)
if(CHIMERA_PYTHON_ENABLED)
  add_subdirectory(python)
endif()
add_subdirectory(fuzz)
