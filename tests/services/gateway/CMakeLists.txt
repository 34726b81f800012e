# The gateway and its backends in-process on loopback (service); the tests
# that run the real forklane-gateway are integration.
fl_add_test(gateway_test LABEL service
  INTEGRATION_TESTS "*BinaryTest.*:GatewayTest.BinaryServesThenStopsOnSigterm"
  SOURCES gateway_test.cc
  LIBS fl_gateway_service fl_allocation_service fl_fleet_monitor_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(gateway_test forklane-gateway)
target_compile_definitions(gateway_test PRIVATE
  FL_GATEWAY_BINARY="$<TARGET_FILE:forklane-gateway>" FL_PROMTOOL="${FL_PROMTOOL}")
