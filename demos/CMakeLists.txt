# Demos. Until the demos issue lands: chimera-demo, a headless run that drops particle
# clusters on the ground and prints energy and momentum per simulated second.
add_executable(chimera-demo drop_clusters.cpp)
target_link_libraries(chimera-demo PRIVATE chimera::pbd)
chimera_target_options(chimera-demo)
