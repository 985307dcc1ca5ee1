# chimera::hybrid - HybridWorld: a Bullet world and a particle world in one, coupled both ways,
# bodies switching representation at step boundaries.
chimera_add_module(hybrid
  source/limits.cpp
  source/hybrid_world.cpp
  source/step.cpp
  source/switching.cpp
  source/coupling.cpp)
target_link_libraries(chimera_hybrid PUBLIC chimera_bridge Chimera::Bullet)
