# chimera::bridge - exact conversions between rigid bodies and particle clusters.
# Pure functions on neutral types; only source/bullet_translation.cpp includes Bullet.
add_library(chimera_bridge
  source/shape_desc.cpp
  source/rigid_state.cpp
  source/cluster_template.cpp
  source/conversion.cpp
  source/fragments.cpp
  source/skinning.cpp
  source/bullet_translation.cpp)
add_library(chimera::bridge ALIAS chimera_bridge)
set_target_properties(chimera_bridge PROPERTIES EXPORT_NAME bridge OUTPUT_NAME chimera_bridge)
target_include_directories(chimera_bridge PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(chimera_bridge PUBLIC chimera_pbd Chimera::Bullet)
target_compile_features(chimera_bridge PUBLIC cxx_std_20)
chimera_target_options(chimera_bridge)
