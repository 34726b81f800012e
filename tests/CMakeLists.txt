# Tests mirror the source tree. Every test executable links fl_test_support
# and is registered with ctest through gtest_discover_tests, with a label that
# says what its tests do (README.md, "Tests"):
#   unit         no server, no network, no child process: core/, sim/, the pure
#                logic of services and tools. `ctest -L unit` takes seconds.
#   service      real servers (gRPC, HTTP) started in-process on loopback,
#                reached over real channels (tests/services/*).
#   integration  real binaries or other child processes: tests/integration,
#                the command-line tests of the tools, *BinaryTest cases.
add_library(fl_test_support INTERFACE)
target_link_libraries(fl_test_support INTERFACE fl_options GTest::gmock GTest::gmock_main)

set(FL_TEST_LABELS unit service integration)

# fl_add_test(NAME LABEL unit|service|integration [INTEGRATION_TESTS filter]
#             SOURCES ... LIBS ...)
# INTEGRATION_TESTS is a gtest filter ("*BinaryTest.*") for the tests of an
# executable that run a real binary: they are labelled `integration`, the
# others LABEL (one executable, discovered twice).
function(fl_add_test name)
  cmake_parse_arguments(ARG "" "LABEL;INTEGRATION_TESTS" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_LABEL IN_LIST FL_TEST_LABELS)
    message(FATAL_ERROR "fl_add_test(${name}): LABEL must be one of ${FL_TEST_LABELS}, got '${ARG_LABEL}'")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE fl_test_support fl_warnings ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    FL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(ARG_INTEGRATION_TESTS)
    gtest_discover_tests(${name} TEST_FILTER "-${ARG_INTEGRATION_TESTS}"
                         PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
    gtest_discover_tests(${name} TEST_FILTER "${ARG_INTEGRATION_TESTS}"
                         PROPERTIES LABELS integration DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${name} PROPERTIES LABELS ${ARG_LABEL} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

add_subdirectory(core/common)
add_subdirectory(core/map)
add_subdirectory(core/plan)
add_subdirectory(core/check)
add_subdirectory(core/routing)
add_subdirectory(core/allocation)
add_subdirectory(core/fleet)
add_subdirectory(sim)
add_subdirectory(sim/navigation)
add_subdirectory(sim/localization)
add_subdirectory(sim/vehicle)
add_subdirectory(sim/scenarios)
add_subdirectory(tools)
if(FL_BUILD_SERVICES)
  add_subdirectory(services/common)
  add_subdirectory(services/routing)
  add_subdirectory(services/allocation)
  add_subdirectory(services/fleet_monitor)
  add_subdirectory(forklift)
  add_subdirectory(services/gateway)
  add_subdirectory(integration)
endif()
