# The simulated forklift (forklane-forklift): the vehicle side of the fleet
# monitor's stream, over the simulator's body (sim/). Not a Forklane service:
# what runs on board a forklift.
add_library(fl_forklift STATIC forklift_agent.cc forklift_body.cc)
target_link_libraries(fl_forklift
  PUBLIC fl_proto fl_sim fl_sim_vehicle fl_fleet fl_service_common
  PRIVATE fl_warnings)

add_executable(forklane-forklift main.cc)
target_link_libraries(forklane-forklift PRIVATE fl_forklift fl_map fl_cli fl_warnings absl::flags)
