add_executable(forklane-plan forklane_plan.cc)
target_link_libraries(forklane-plan PRIVATE fl_routing fl_check fl_plan fl_map fl_cli fl_warnings
  absl::flags absl::str_format absl::time)
