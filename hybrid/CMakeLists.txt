# chimera::hybrid - HybridWorld (Bullet + particles). Placeholder target until its issue lands.
add_library(chimera_hybrid INTERFACE)
add_library(chimera::hybrid ALIAS chimera_hybrid)
set_target_properties(chimera_hybrid PROPERTIES EXPORT_NAME hybrid)
target_link_libraries(chimera_hybrid INTERFACE chimera_bridge Chimera::Bullet)
