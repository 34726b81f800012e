# The conflict checker deliberately does not link fl_routing: it is the
# independent oracle for the planner.
add_library(fl_check STATIC
  conflict_checker.cc
)
target_link_libraries(fl_check
  PUBLIC fl_map fl_plan
  PRIVATE fl_warnings)
add_library(forklane::check ALIAS fl_check)
