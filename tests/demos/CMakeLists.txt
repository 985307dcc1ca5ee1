# Tests of the demos: every bundled scene loads, bad scene files give the promised errors, the
# comparison runner (library and chimera-demo) writes every file with the expected fields, and
# the viewer's throw, skinned cluster meshes and snapshot keys do what they promise (no window
# needed).
find_package(nlohmann_json 3 REQUIRED)
add_executable(chimera_demos_tests
  test_scene_loader.cpp
  test_comparison.cpp
  test_frames.cpp
  test_viewer_interaction.cpp
  test_penetration.cpp
  test_showcase.cpp)
target_link_libraries(chimera_demos_tests PRIVATE chimera_compare chimera_interaction
                      nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(chimera_demos_tests PRIVATE
  CHIMERA_DEMO_EXE="$<TARGET_FILE:chimera-demo>")
add_dependencies(chimera_demos_tests chimera-demo)
chimera_target_options(chimera_demos_tests)
# Mesa and X keep allocations until exit; LSAN_OPTIONS leaves tests/run's ASAN_OPTIONS alone.
set(CHIMERA_DEMOS_TEST_ENV "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
gtest_discover_tests(chimera_demos_tests DISCOVERY_TIMEOUT 60
                     PROPERTIES TIMEOUT 300 ENVIRONMENT ${CHIMERA_DEMOS_TEST_ENV})

# The game example, run headless for 10 s: the tower got hit, bodies switched, boxes fell.
add_test(NAME chimera_game_example COMMAND game_example --frames 600)
set_tests_properties(chimera_game_example PROPERTIES
  PASS_REGULAR_EXPRESSION "tower hit [1-9][0-9]* times, door hit [0-9]+ times, [1-9][0-9]* switches, [1-9][0-9]* boxes fell"
  FAIL_REGULAR_EXPRESSION "error"
  TIMEOUT 120)

# The viewer test, when the viewer is built (same detection as demos/CMakeLists.txt; tests/ is
# configured before demos/, so the target cannot be asked for yet).
find_package(OpenGL COMPONENTS OpenGL)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TEST_GLFW QUIET glfw3)
pkg_check_modules(TEST_IMGUI QUIET imgui)
if(OpenGL_OpenGL_FOUND AND TEST_GLFW_FOUND AND TEST_IMGUI_FOUND)
  add_executable(chimera_viewer_tests test_viewer.cpp)
  target_link_libraries(chimera_viewer_tests PRIVATE chimera_render GTest::gtest_main)
  target_compile_definitions(chimera_viewer_tests PRIVATE CHIMERA_VIEWER_EXE="$<TARGET_FILE:chimera-viewer>")
  add_dependencies(chimera_viewer_tests chimera-viewer)
  chimera_target_options(chimera_viewer_tests)
  gtest_discover_tests(chimera_viewer_tests DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300 ENVIRONMENT ${CHIMERA_DEMOS_TEST_ENV})
endif()
