fl_add_test(forklane_plan_test SOURCES forklane_plan_test.cc LIBS fl_plan fl_check fl_map)
add_dependencies(forklane_plan_test forklane-plan)
target_compile_definitions(forklane_plan_test PRIVATE FL_PLAN_BINARY="$<TARGET_FILE:forklane-plan>")
