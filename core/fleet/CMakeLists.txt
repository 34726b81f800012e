# The fleet monitor's core (no gRPC): the warehouse clock and the progress
# monitor that decides the paper's task status 0/1/2.
add_library(fl_fleet STATIC
  clock.cc
  progress_monitor.cc
)
target_link_libraries(fl_fleet
  PUBLIC fl_routing fl_map fl_common absl::flat_hash_map absl::status absl::statusor
         absl::strings absl::str_format
  PRIVATE fl_warnings)
add_library(forklane::fleet ALIAS fl_fleet)
