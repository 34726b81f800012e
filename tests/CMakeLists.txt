# Tests mirror the source tree. Every test executable links fl_test_support
# and is registered with ctest through gtest_discover_tests, labelled `unit`.
add_library(fl_test_support INTERFACE)
target_link_libraries(fl_test_support INTERFACE fl_options GTest::gmock GTest::gmock_main)

# fl_add_test(NAME SOURCES... LIBS ...)
function(fl_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE fl_test_support fl_warnings ${ARG_LIBS})
  target_compile_definitions(${name} PRIVATE
    FL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" FL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(core/map)
add_subdirectory(core/plan)
add_subdirectory(core/check)
add_subdirectory(core/routing)
add_subdirectory(core/allocation)
add_subdirectory(core/fleet)
add_subdirectory(sim)
add_subdirectory(tools)
if(FL_BUILD_SERVICES)
  add_subdirectory(services/routing)
  add_subdirectory(services/allocation)
  add_subdirectory(services/fleet_monitor)
  add_subdirectory(services/forklift_sim)
endif()
