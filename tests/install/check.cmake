# Run by the chimera_install_consumer test (see CMakeLists.txt):
#   cmake -DBUILD_DIR=<Chimera build tree> -DCONSUMER_SOURCE=<consumer project>
#         -DWORK_DIR=<scratch folder> -DCXX_COMPILER=<c++> -DBUILD_TYPE=<config>
#         [-DCXX_FLAGS=...] [-DLINKER_FLAGS=...] -P check.cmake
# (a) installs the build tree into WORK_DIR/prefix, (b) configures and builds the consumer
# against that prefix only, (c) runs it. Fails with the step's output on the first error.
foreach(var BUILD_DIR CONSUMER_SOURCE WORK_DIR CXX_COMPILER BUILD_TYPE)
  if(NOT DEFINED ${var} OR "${${var}}" STREQUAL "")
    message(FATAL_ERROR "check.cmake: ${var} is not set")
  endif()
endforeach()

set(prefix ${WORK_DIR}/prefix)
set(build ${WORK_DIR}/build)
file(REMOVE_RECURSE ${WORK_DIR})

function(run_step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "install consumer test: ${what} failed (${rc}):\n${out}")
  endif()
  message(STATUS "install consumer test: ${what}: ok")
  set(step_output "${out}" PARENT_SCOPE)
endfunction()

# (a) Install.
run_step("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
if(NOT EXISTS ${prefix}/lib/cmake/Chimera/ChimeraConfig.cmake
   AND NOT EXISTS ${prefix}/lib64/cmake/Chimera/ChimeraConfig.cmake)
  file(GLOB_RECURSE found RELATIVE ${prefix} ${prefix}/*)
  message(FATAL_ERROR "install consumer test: no ChimeraConfig.cmake in ${prefix}; installed:\n${found}")
endif()
if(NOT EXISTS ${prefix}/include/chimera/pbd/particle_world.h)
  message(FATAL_ERROR "install consumer test: chimera/pbd/particle_world.h was not installed")
endif()

# (b) Configure and build the consumer against the prefix only: no package registry, and the
# source tree's headers are nowhere on its include path.
run_step("configure consumer"
         ${CMAKE_COMMAND} -S ${CONSUMER_SOURCE} -B ${build}
         -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
         -DCMAKE_CXX_COMPILER=${CXX_COMPILER}
         "-DCMAKE_CXX_FLAGS=${CXX_FLAGS}"
         "-DCMAKE_EXE_LINKER_FLAGS=${LINKER_FLAGS}"
         -DCMAKE_PREFIX_PATH=${prefix}
         -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
         -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON)
run_step("build consumer" ${CMAKE_COMMAND} --build ${build})

# (c) Run it.
run_step("run consumer" ${build}/chimera_consumer)
message(STATUS "${step_output}")
