# The service in-process on loopback (service); FleetMonitorBinaryTest runs
# the real forklane-fleet-monitor (integration). The fault rules need no
# server (unit).
fl_add_test(fleet_monitor_service_test LABEL service INTEGRATION_TESTS "*BinaryTest.*"
  SOURCES fleet_monitor_service_test.cc
  LIBS fl_fleet_monitor_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(fleet_monitor_service_test forklane-fleet-monitor)
target_compile_definitions(fleet_monitor_service_test PRIVATE
  FL_FLEET_MONITOR_BINARY="$<TARGET_FILE:forklane-fleet-monitor>" FL_PROMTOOL="${FL_PROMTOOL}")
fl_add_test(fleet_monitor_faults_test LABEL unit SOURCES faults_test.cc LIBS fl_fleet_monitor_service fl_map)
