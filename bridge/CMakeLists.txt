# chimera::bridge - exact conversions between rigid bodies and particle clusters.
# Pure functions on neutral types; only source/bullet_translation.cpp includes Bullet.
chimera_add_module(bridge
  source/shape_desc.cpp
  source/rigid_state.cpp
  source/cluster_template.cpp
  source/conversion.cpp
  source/fragments.cpp
  source/skinning.cpp
  source/bullet_translation.cpp)
target_link_libraries(chimera_bridge PUBLIC chimera_pbd Chimera::Bullet)
