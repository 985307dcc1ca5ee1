# Install consumer test: installs this build tree into a temporary prefix, then configures,
# builds and runs a tiny project that uses it through find_package(Chimera) alone.
#
# Under CHIMERA_SANITIZE the installed libraries are instrumented, so the consumer is built
# with the same sanitizer compile and link options (taken from the top-level directory, where
# CMakeLists.txt adds them) and runs under ASan/UBSan too.
get_property(_chimera_compile_options DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTY COMPILE_OPTIONS)
get_property(_chimera_link_options DIRECTORY ${PROJECT_SOURCE_DIR} PROPERTY LINK_OPTIONS)
list(JOIN _chimera_compile_options " " _chimera_cxx_flags)
list(JOIN _chimera_link_options " " _chimera_linker_flags)
if(CMAKE_BUILD_TYPE)
  set(_chimera_consumer_build_type ${CMAKE_BUILD_TYPE})
else()
  set(_chimera_consumer_build_type RelWithDebInfo)
endif()

add_test(NAME chimera_install_consumer
         COMMAND ${CMAKE_COMMAND}
                 -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/consumer
                 -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer-test
                 -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
                 -DBUILD_TYPE=${_chimera_consumer_build_type}
                 "-DCXX_FLAGS=${_chimera_cxx_flags}"
                 "-DLINKER_FLAGS=${_chimera_linker_flags}"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check.cmake)
set_tests_properties(chimera_install_consumer PROPERTIES TIMEOUT 300 LABELS install)
