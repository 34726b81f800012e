# The forklift simulator's algorithms (no gRPC).
add_library(fl_sim STATIC
  route_follower.cc
)
target_link_libraries(fl_sim PUBLIC fl_routing fl_map fl_common PRIVATE fl_warnings)
add_library(forklane::sim ALIAS fl_sim)

add_subdirectory(navigation)  # the on-board local planner (docs/navigation.md)
add_subdirectory(localization)  # motion, odometry, reflectors and the EKF (docs/localization.md)
add_subdirectory(vehicle)  # the physical forklift: motion, EKF, local planner, faults (docs/vehicle.md)
