# The `chimera` Python package: a pybind11 extension (chimera/_chimera.*.so) over HybridWorld,
# ParticleWorld, the scenes library and the comparison runner, plus chimera/__init__.py, the
# type stubs (__init__.pyi) and py.typed. Built into ${CMAKE_CURRENT_BINARY_DIR}/chimera, so
# PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR} imports it from the build tree; installed into
# CHIMERA_PYTHON_INSTALL_DIR (default: the interpreter's site-packages, Python3_SITEARCH).
pybind11_add_module(chimera_python MODULE
  module.cpp
  particle_view.cpp
  bind_types.cpp
  bind_particle_world.cpp
  bind_hybrid_world.cpp
  bind_scenes.cpp)
target_link_libraries(chimera_python PRIVATE chimera::hybrid chimera_compare)
chimera_target_options(chimera_python)
# GCC 12 reports a false maybe-uninitialized inside pybind11 2.10's Eigen caster
# (pybind11/eigen/matrix.h: `value = Type(rows, cols)` for a fixed-size vector).
target_compile_options(chimera_python PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
set(CHIMERA_PYTHON_PACKAGE_DIR ${CMAKE_CURRENT_BINARY_DIR}/chimera)
set_target_properties(chimera_python PROPERTIES
  OUTPUT_NAME _chimera
  LIBRARY_OUTPUT_DIRECTORY ${CHIMERA_PYTHON_PACKAGE_DIR})
set(_chimera_python_files chimera/__init__.py chimera/__init__.pyi chimera/py.typed)
foreach(f IN LISTS _chimera_python_files)
  configure_file(${f} ${CMAKE_CURRENT_BINARY_DIR}/${f} COPYONLY)
endforeach()

# Default: the interpreter's own site-packages (sysconfig's default scheme, where pip installs:
# /usr/local/lib/python3.11/dist-packages for Debian's python3; FindPython's Python3_SITEARCH is
# the distribution's /usr/lib/python3/dist-packages there), relative to the install prefix when
# it lies under it (lib/python3.11/dist-packages for the default prefix /usr/local), so
# `cmake --install build --prefix P` puts the package under P instead. A relative value is
# under the prefix, an absolute one is used as it is.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import sysconfig; print(sysconfig.get_paths()['platlib'])"
                OUTPUT_VARIABLE _chimera_site OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
if(NOT _rc EQUAL 0 OR _chimera_site STREQUAL "")
  set(_chimera_site ${Python3_SITEARCH})
endif()
file(RELATIVE_PATH _chimera_relative ${CMAKE_INSTALL_PREFIX} ${_chimera_site})
if(NOT _chimera_relative MATCHES "^\\.\\.")
  set(_chimera_site ${_chimera_relative})
endif()
set(CHIMERA_PYTHON_INSTALL_DIR "${_chimera_site}" CACHE PATH
    "Where cmake --install puts the chimera Python package (relative: under the prefix)")
install(TARGETS chimera_python LIBRARY DESTINATION ${CHIMERA_PYTHON_INSTALL_DIR}/chimera
        COMPONENT python)
install(FILES ${_chimera_python_files} DESTINATION ${CHIMERA_PYTHON_INSTALL_DIR}/chimera
        COMPONENT python)
# The bundled scenes travel with the package (chimera.load_scene("wall") after an install).
install(DIRECTORY ${PROJECT_SOURCE_DIR}/demos/scenes/ DESTINATION ${CHIMERA_PYTHON_INSTALL_DIR}/chimera/scenes
        COMPONENT python FILES_MATCHING PATTERN "*.json")
