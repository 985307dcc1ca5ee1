# Wraps Debian's Bullet (single precision) in one imported target, Chimera::Bullet.
# Debian's BulletConfig.cmake sets relative paths and exports no targets, so we use
# pkg-config's bullet.pc, which is correct, and give the result a single name.
if(NOT TARGET Chimera::Bullet)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CHIMERA_BULLET QUIET IMPORTED_TARGET bullet)
  if(NOT CHIMERA_BULLET_FOUND)
    message(FATAL_ERROR "Chimera needs Bullet (Debian: apt-get install libbullet-dev); pkg-config found no 'bullet'")
  endif()
  add_library(Chimera::Bullet INTERFACE IMPORTED)
  set_target_properties(Chimera::Bullet PROPERTIES INTERFACE_LINK_LIBRARIES PkgConfig::CHIMERA_BULLET)
endif()
