fl_add_test(gateway_test SOURCES gateway_test.cc
  LIBS fl_gateway_service fl_allocation_service fl_fleet_monitor_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(gateway_test forklane-gateway)
target_compile_definitions(gateway_test PRIVATE
  FL_GATEWAY_BINARY="$<TARGET_FILE:forklane-gateway>" FL_PROMTOOL="${FL_PROMTOOL}")
