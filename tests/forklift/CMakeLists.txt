# The real forklane-forklift binary against in-process servers: integration.
fl_add_test(forklift_sim_test LABEL integration SOURCES forklift_sim_test.cc
  LIBS fl_fleet_monitor_service fl_routing_service fl_sim_vehicle fl_map)
add_dependencies(forklift_sim_test forklane-forklift)
target_compile_definitions(forklift_sim_test PRIVATE FL_FORKLIFT_BINARY="$<TARGET_FILE:forklane-forklift>")
