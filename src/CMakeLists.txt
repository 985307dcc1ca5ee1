# chimera::pbd - the XPBD particle solver. Eigen only: no Bullet, no bodies.
chimera_add_module(pbd
  source/collider.cpp
  source/kernels.cpp
  source/particle_world.cpp
  source/spatial_hash.cpp
  source/triangle_mesh.cpp)
target_link_libraries(chimera_pbd PUBLIC Eigen3::Eigen)
