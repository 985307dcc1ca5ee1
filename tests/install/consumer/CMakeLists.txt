# A tiny project using an installed Chimera, as a user would: find_package + one target.
cmake_minimum_required(VERSION 3.25)
project(ChimeraConsumer LANGUAGES CXX)

find_package(Chimera REQUIRED)
message(STATUS "Chimera ${Chimera_VERSION} from ${Chimera_DIR}")

add_executable(chimera_consumer main.cpp)
target_link_libraries(chimera_consumer PRIVATE chimera::pbd)
