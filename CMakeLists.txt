cmake_minimum_required(VERSION 3.25)
project(Chimera VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Hybrid rigid-body / particle physics: Bullet rigid bodies and an XPBD particle solver")

option(CHIMERA_BUILD_TESTS "Build Chimera's tests" ${PROJECT_IS_TOP_LEVEL})
option(CHIMERA_BUILD_BENCHMARKS "Build Chimera's benchmarks (tests/bench)" ${PROJECT_IS_TOP_LEVEL})
option(CHIMERA_BUILD_DEMOS "Build Chimera's demos" ${PROJECT_IS_TOP_LEVEL})
option(CHIMERA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CHIMERA_TSAN "Build with ThreadSanitizer (tests/run --tsan)" OFF)
option(CHIMERA_WERROR "Treat warnings as errors in Chimera's own targets (CI; off for users)" OFF)
# The Python package (hybrid/python/README.md) needs the demos' scene and comparison libraries,
# and is not built under the sanitizers (an ASan extension would need the runtime preloaded
# into the interpreter).
if(CHIMERA_SANITIZE OR CHIMERA_TSAN)
  set(_chimera_python_default OFF)
else()
  set(_chimera_python_default ${PROJECT_IS_TOP_LEVEL})
endif()
option(CHIMERA_BUILD_PYTHON "Build the chimera Python package (pybind11; needs CHIMERA_BUILD_DEMOS)"
       ${_chimera_python_default})

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # for tests/tidy
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(Threads REQUIRED)  # the particle world's ThreadPool
include(${CMAKE_CURRENT_SOURCE_DIR}/.cmake/ChimeraBullet.cmake)

if(CHIMERA_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CHIMERA_TSAN)
  if(CHIMERA_SANITIZE)
    message(FATAL_ERROR "CHIMERA_TSAN and CHIMERA_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

# Warnings and determinism flags, applied PRIVATE to each of our targets.
function(chimera_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -ffp-contract=off)
  if(CHIMERA_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# One library module: target chimera_<name>, alias and export name chimera::<name>, public
# headers in <module>/include, C++20, our warnings.
function(chimera_add_module name)
  set(target chimera_${name})
  add_library(${target} ${ARGN})
  add_library(chimera::${name} ALIAS ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME ${target})
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${target} PUBLIC cxx_std_20)
  chimera_target_options(${target})
endfunction()

add_subdirectory(src)
add_subdirectory(bridge)
add_subdirectory(hybrid)

add_library(chimera INTERFACE)
add_library(chimera::chimera ALIAS chimera)
target_link_libraries(chimera INTERFACE chimera_pbd chimera_bridge chimera_hybrid)
set_target_properties(chimera PROPERTIES EXPORT_NAME chimera)

# ---- install: headers, libraries and a package config for find_package(Chimera) ----
install(TARGETS chimera_pbd chimera_bridge chimera_hybrid chimera EXPORT ChimeraTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY src/include/ bridge/include/ hybrid/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
set(CHIMERA_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/Chimera)
install(EXPORT ChimeraTargets NAMESPACE chimera:: DESTINATION ${CHIMERA_CMAKE_DIR})
configure_package_config_file(.cmake/ChimeraConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ChimeraConfig.cmake
                              INSTALL_DESTINATION ${CHIMERA_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ChimeraConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ChimeraConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ChimeraConfigVersion.cmake
              .cmake/ChimeraBullet.cmake DESTINATION ${CHIMERA_CMAKE_DIR})


# ---- the Python package ----
# Debian's interpreter (/usr/bin/python3, with python3-numpy, -pytest, -matplotlib) unless
# Python3_EXECUTABLE is given: an interpreter earlier on PATH (pyenv, a venv) may lack numpy.
set(CHIMERA_PYTHON_ENABLED OFF)
if(CHIMERA_SANITIZE)
  message(STATUS "chimera Python package and tests/python: skipped under CHIMERA_SANITIZE")
elseif(CHIMERA_BUILD_PYTHON AND NOT CHIMERA_BUILD_DEMOS)
  message(STATUS "chimera Python package: not built (needs CHIMERA_BUILD_DEMOS)")
elseif(CHIMERA_BUILD_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the chimera package")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
  if(Python3_FOUND)
    find_package(pybind11 2.10 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(CHIMERA_PYTHON_ENABLED ON)
    add_subdirectory(hybrid/python)
  else()
    message(STATUS "chimera Python package: not built (needs python3-dev, python3-numpy and "
                   "pybind11-dev: .ci/install-deps)")
  endif()
endif()

if(CHIMERA_BUILD_TESTS OR CHIMERA_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CHIMERA_BUILD_DEMOS)
  add_subdirectory(demos)
endif()
