add_library(fl_forklift_sim STATIC forklift_agent.cc forklift_body.cc)
target_link_libraries(fl_forklift_sim
  PUBLIC fl_proto fl_sim fl_sim_vehicle fl_fleet fl_service_common
  PRIVATE fl_warnings)

add_executable(forklane-forklift main.cc)
target_link_libraries(forklane-forklift PRIVATE fl_forklift_sim fl_map fl_cli fl_warnings absl::flags)
