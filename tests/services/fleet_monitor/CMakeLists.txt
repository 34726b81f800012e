# The service in-process on loopback (service); FleetMonitorBinaryTest runs
# the real forklane-fleet-monitor (integration). The conversions need no
# server (unit).
fl_add_test(fleet_monitor_service_test LABEL service INTEGRATION_TESTS "*BinaryTest.*"
  SOURCES fleet_monitor_service_test.cc session_registry_test.cc
  LIBS fl_fleet_monitor_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(fleet_monitor_service_test forklane-fleet-monitor)
target_compile_definitions(fleet_monitor_service_test PRIVATE
  FL_FLEET_MONITOR_BINARY="$<TARGET_FILE:forklane-fleet-monitor>" FL_PROMTOOL="${FL_PROMTOOL}")
fl_add_test(fleet_monitor_convert_test LABEL unit SOURCES convert_test.cc LIBS fl_fleet_monitor_service fl_map)
