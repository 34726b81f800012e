# The whole warehouse of real binaries on loopback (warehouse.h).
fl_add_test(warehouse_integration_test LABEL integration
  SOURCES warehouse.cc warehouse_test.cc fault_scenarios_test.cc
  LIBS fl_warehouse fl_sim_vehicle fl_service_common fl_check fl_plan fl_map fl_proto PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
add_dependencies(warehouse_integration_test
  forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway forklane-forklift)
target_compile_definitions(warehouse_integration_test PRIVATE FL_PROMTOOL="${FL_PROMTOOL}")
