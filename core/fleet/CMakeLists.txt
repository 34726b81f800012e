# The fleet monitor's core (no gRPC): the warehouse clock, the progress
# monitor that decides the paper's task status 0/1/2, faults and wrecks, and
# the supervisor that acts on them through the routing and allocation ports.
add_library(fl_fleet STATIC
  clock.cc
  faults.cc
  progress_monitor.cc
  supervisor.cc
)
target_link_libraries(fl_fleet
  PUBLIC fl_routing fl_map fl_plan fl_common absl::flat_hash_map absl::flat_hash_set absl::status absl::statusor
         absl::strings absl::str_format absl::synchronization
  PRIVATE fl_warnings)
add_library(forklane::fleet ALIAS fl_fleet)
