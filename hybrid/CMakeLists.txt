# chimera::hybrid - HybridWorld: a Bullet world and a particle world in one, coupled both ways,
# bodies switching representation at step boundaries.
add_library(chimera_hybrid
  source/hybrid_world.cpp
  source/step.cpp
  source/switching.cpp
  source/coupling.cpp)
add_library(chimera::hybrid ALIAS chimera_hybrid)
set_target_properties(chimera_hybrid PROPERTIES EXPORT_NAME hybrid OUTPUT_NAME chimera_hybrid)
target_include_directories(chimera_hybrid PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(chimera_hybrid PUBLIC chimera_bridge Chimera::Bullet)
target_compile_features(chimera_hybrid PUBLIC cxx_std_20)
chimera_target_options(chimera_hybrid)
