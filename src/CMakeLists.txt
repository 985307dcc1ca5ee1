# chimera::pbd - the XPBD particle solver. Eigen only: no Bullet, no bodies.
chimera_add_module(pbd
  source/body_joints.cpp
  source/broad_phase.cpp
  source/collider.cpp
  source/constraint_graph.cpp
  source/constraint_solvers.cpp
  source/contact_summaries.cpp
  source/contact_solver.cpp
  source/distance_solver.cpp
  source/energy_guard.cpp
  source/group_storage.cpp
  source/particle_world.cpp
  source/projections.cpp
  source/rigid_proxies.cpp
  source/shape_matching.cpp
  source/solver_step.cpp
  source/spatial_hash.cpp
  source/thread_pool.cpp
  source/triangle_mesh.cpp
  source/validation.cpp)
target_link_libraries(chimera_pbd PUBLIC Eigen3::Eigen Threads::Threads)
