# Demos: the scenes library (shared by demos, tests and benchmarks), the comparison runner and
# chimera-demo. Everything here comes from Debian packages (.ci/install-deps).
find_package(nlohmann_json 3 REQUIRED)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

# Scenes: JSON scene files -> validated Scene -> a HybridWorld in each representation.
add_library(chimera_scenes STATIC scenes/scene.cpp scenes/scene_world.cpp)
add_library(chimera::scenes ALIAS chimera_scenes)
target_include_directories(chimera_scenes PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/scenes)
target_link_libraries(chimera_scenes PUBLIC chimera::hybrid PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(chimera_scenes PRIVATE
  CHIMERA_SCENES_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/scenes")
chimera_target_options(chimera_scenes)

# The renderer (OpenGL 3.3 core) and images (PNG through libpng). It links no OpenGL library:
# the program using it brings one, OSMesa for the headless runner, libGL for the viewer, as
# both export the same gl* functions and only one may be loaded.
add_library(chimera_render STATIC compare/renderer.cpp compare/draw_list.cpp compare/body_mesh.cpp
            compare/image.cpp)
target_include_directories(chimera_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/compare)
target_link_libraries(chimera_render PUBLIC chimera_scenes PNG::PNG)
chimera_target_options(chimera_render)

# The comparison runner: metrics, summary.json, timeline.csv, PNG plots and rendered frames
# (offscreen OpenGL through Mesa's OSMesa).
add_library(chimera_compare STATIC
  compare/comparison.cpp
  compare/report_files.cpp
  compare/plot.cpp
  compare/offscreen_context.cpp)
add_library(chimera::compare ALIAS chimera_compare)
target_link_libraries(chimera_compare PUBLIC chimera_render PkgConfig::OSMESA
                      PRIVATE nlohmann_json::nlohmann_json)
chimera_target_options(chimera_compare)

add_executable(chimera-demo chimera_demo.cpp)
target_link_libraries(chimera-demo PRIVATE chimera_compare)
chimera_target_options(chimera-demo)

# The game-style example (README, "Using Chimera in a game"): queries, contact events, a
# kinematic door, headless; run and checked by tests/demos (chimera_game_example).
add_executable(game_example game_example.cpp)
target_link_libraries(game_example PRIVATE chimera::hybrid)
chimera_target_options(game_example)

# The viewer's mouse actions (picking, throwing), without GUI code so tests can call them.
add_library(chimera_interaction STATIC viewer/interaction.cpp)
target_include_directories(chimera_interaction PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/viewer)
target_link_libraries(chimera_interaction PUBLIC chimera_scenes)
chimera_target_options(chimera_interaction)

# chimera-viewer: GLFW + OpenGL 3.3 + Dear ImGui (Debian's libimgui-dev ships a static library
# with the GLFW and OpenGL 3 backends). Built when those packages are present.
find_package(OpenGL COMPONENTS OpenGL)
pkg_check_modules(GLFW IMPORTED_TARGET glfw3)
pkg_check_modules(IMGUI IMPORTED_TARGET imgui)
if(OpenGL_OpenGL_FOUND AND GLFW_FOUND AND IMGUI_FOUND)
  add_executable(chimera-viewer viewer/chimera_viewer.cpp)
  target_link_libraries(chimera-viewer PRIVATE chimera_render chimera_interaction PkgConfig::IMGUI PkgConfig::GLFW
                        OpenGL::OpenGL ${CMAKE_DL_LIBS})
  chimera_target_options(chimera-viewer)
else()
  message(STATUS "chimera-viewer: not built (needs libglfw3-dev, libimgui-dev, libgl-dev)")
endif()
