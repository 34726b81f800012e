add_executable(planner_microbench planner_microbench.cc)
target_link_libraries(planner_microbench PRIVATE fl_routing fl_warnings benchmark::benchmark)

# The allocation service's order book per change (docs/benchmarks.md).
add_executable(allocation_microbench allocation_microbench.cc)
target_link_libraries(allocation_microbench PRIVATE fl_allocation fl_warnings benchmark::benchmark)

# The assignment of orders to forklifts at fleet sizes (docs/benchmarks.md).
add_executable(assignment_microbench assignment_microbench.cc)
target_link_libraries(assignment_microbench PRIVATE fl_allocation fl_warnings benchmark::benchmark absl::flat_hash_map)

# The fleet supervisor's report handling at fleet sizes (docs/benchmarks.md).
add_executable(fleet_monitor_bench fleet_monitor_bench.cc)
target_link_libraries(fleet_monitor_bench PRIVATE fl_fleet fl_warnings benchmark::benchmark)

# Routing's planning time per mission in a busy generated warehouse (docs/benchmarks.md).
add_executable(mission_stream_bench mission_stream_bench.cc)
target_link_libraries(mission_stream_bench PRIVATE fl_routing fl_plan fl_map fl_cli fl_warnings
  absl::flags absl::str_format absl::time nlohmann_json::nlohmann_json)
