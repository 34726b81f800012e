cmake_minimum_required(VERSION 3.25)
project(forklane VERSION 0.1.0 DESCRIPTION "Routing and fleet control for intelligent warehouses"
        LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FL_BUILD_TESTS "Build the tests" ON)
option(FL_BUILD_BENCH "Build the benchmarks" ON)

find_program(FL_CCACHE ccache)
if(FL_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${FL_CCACHE})
endif()

include(cmake/ForklaneOptions.cmake)
include(cmake/ForklaneDeps.cmake)

add_subdirectory(core)
add_subdirectory(tools)
if(FL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
