# chimera::hybrid - HybridWorld: a Bullet world and a particle world in one, coupled both ways,
# bodies switching representation at step boundaries. One concept per source file (README.md).
chimera_add_module(hybrid
  source/limits.cpp
  source/hybrid_world.cpp
  source/ccd_world.cpp
  source/pair_cache.cpp
  source/bodies.cpp
  source/static_geometry.cpp
  source/contact_events.cpp
  source/debug_draw.cpp
  source/template_cache.cpp
  source/queries.cpp
  source/spatial_queries.cpp
  source/collision_filtering.cpp
  source/actions.cpp
  source/ropes.cpp
  source/joints.cpp
  source/switching.cpp
  source/coupling.cpp
  source/policies.cpp
  source/quarantine.cpp
  source/step.cpp
  source/energy_ledger.cpp
  source/snapshot.cpp)
target_link_libraries(chimera_hybrid PUBLIC chimera_bridge Chimera::Bullet)
