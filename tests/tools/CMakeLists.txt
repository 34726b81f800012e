fl_add_test(forklane_plan_test SOURCES forklane_plan_test.cc LIBS fl_plan fl_check fl_map)
add_dependencies(forklane_plan_test forklane-plan)
target_compile_definitions(forklane_plan_test PRIVATE FL_PLAN_BINARY="$<TARGET_FILE:forklane-plan>")

if(FL_BUILD_SERVICES)
  fl_add_test(forklanectl_test SOURCES forklanectl_test.cc LIBS absl::time absl::strings)
  add_dependencies(forklanectl_test forklanectl forklane-routing)
  target_compile_definitions(forklanectl_test PRIVATE
    FL_FORKLANECTL="$<TARGET_FILE:forklanectl>" FL_ROUTING_BINARY="$<TARGET_FILE:forklane-routing>")
endif()
add_subdirectory(warehouse)
