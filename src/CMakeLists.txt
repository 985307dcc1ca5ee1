# chimera::pbd - the XPBD particle solver. Eigen only: no Bullet, no bodies.
add_library(chimera_pbd
  source/collider.cpp
  source/kernels.cpp
  source/particle_world.cpp
  source/spatial_hash.cpp
  source/triangle_mesh.cpp)
add_library(chimera::pbd ALIAS chimera_pbd)
set_target_properties(chimera_pbd PROPERTIES EXPORT_NAME pbd OUTPUT_NAME chimera_pbd)
target_include_directories(chimera_pbd PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(chimera_pbd PUBLIC Eigen3::Eigen)
target_compile_features(chimera_pbd PUBLIC cxx_std_20)
chimera_target_options(chimera_pbd)
