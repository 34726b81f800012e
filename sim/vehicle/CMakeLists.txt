# The physical simulated forklift (no gRPC): kinematics, odometry, reflector
# sensor and EKF driving the local planner's paths along a timed route, with
# fault injection and its executed trace (docs/vehicle.md).
add_library(fl_sim_vehicle STATIC
  vehicle.cc
  protective_field.cc
  trace.cc
)
target_link_libraries(fl_sim_vehicle
  PUBLIC fl_sim fl_sim_navigation fl_sim_localization fl_routing fl_map fl_common
  PRIVATE fl_warnings absl::str_format)
add_library(forklane::sim_vehicle ALIAS fl_sim_vehicle)
