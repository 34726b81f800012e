add_library(fl_routing STATIC
  reservation_table.cc
  sipp_planner.cc
  fleet_planner.cc
)
target_link_libraries(fl_routing
  PUBLIC fl_map fl_plan absl::flat_hash_map absl::flat_hash_set absl::span absl::time
         absl::synchronization
  PRIVATE fl_warnings)
add_library(forklane::routing ALIAS fl_routing)
