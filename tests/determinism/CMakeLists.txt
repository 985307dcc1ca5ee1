# Determinism across processes and builds (tests/determinism/README.md): hash_scene prints the
# state hash of every step of a scene; the test runs it twice in this build and compares, and
# compares with the builds tests/determinism/run made (g++ Release, clang++-14 Release, g++
# RelWithDebInfo) when they exist and are up to date.
add_executable(hash_scene hash_scene.cpp)
# chimera_scenes is defined in demos/, after tests/: linked by name.
target_link_libraries(hash_scene PRIVATE chimera_scenes)
chimera_target_options(hash_scene)

# Sanitizer builds compare their two processes only (tests/determinism/README.md).
set(self_only "")
if(CHIMERA_SANITIZE)
  set(self_only --self-only)
endif()
add_test(NAME determinism.hashes
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check $<TARGET_FILE:hash_scene> ${PROJECT_SOURCE_DIR}
                 ${self_only})
set_tests_properties(determinism.hashes PROPERTIES LABELS determinism TIMEOUT 900)
