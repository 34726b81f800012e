# The forklift's local navigation (no gRPC): occupancy grid, A*, local planner.
add_library(fl_sim_navigation STATIC
  occupancy_grid.cc
  astar.cc
  local_planner.cc
)
target_link_libraries(fl_sim_navigation
  PUBLIC fl_sim_localization fl_map fl_routing fl_common
  PRIVATE fl_warnings)
add_library(forklane::sim_navigation ALIAS fl_sim_navigation)
