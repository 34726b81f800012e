# forklane-warehouse: unit tests of fl_warehouse, its loopback and process
# parts, CLI tests with stand-in services, and the end-to-end run of the
# paper's scenario on the real binaries (WarehouseRunTest).
if(NOT FL_BUILD_SERVICES)
  return()
endif()

# The pure logic of fl_warehouse (unit).
fl_add_test(warehouse_test LABEL unit
  SOURCES
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
    executed_plan_test.cc
    metrics_text_test.cc
    run_report_test.cc
    scenario_test.cc
    startup_wait_test.cc
  LIBS fl_warehouse fl_routing fl_check nlohmann_json::nlohmann_json)

# Its gateway client against an in-process HTTP server, and its port checks,
# on loopback (service).
fl_add_test(warehouse_loopback_test LABEL service
  SOURCES gateway_client_test.cc ports_test.cc order_submitter_test.cc
  LIBS fl_warehouse PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)

# Its process supervisor, on /bin/sh children (integration).
fl_add_test(warehouse_supervisor_test LABEL integration SOURCES process_supervisor_test.cc LIBS fl_warehouse)

fl_add_test(warehouse_cli_test LABEL integration SOURCES warehouse_cli_test.cc LIBS absl::strings absl::time)
add_dependencies(warehouse_cli_test forklane-warehouse)
target_compile_definitions(warehouse_cli_test PRIVATE FL_WAREHOUSE_BINARY="$<TARGET_FILE:forklane-warehouse>")

fl_add_test(warehouse_run_test LABEL integration SOURCES warehouse_run_test.cc LIBS fl_plan absl::strings)
add_dependencies(warehouse_run_test forklane-warehouse)
foreach(binary forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway forklane-forklift)
  if(TARGET ${binary})
    add_dependencies(warehouse_run_test ${binary})
  endif()
endforeach()
target_compile_definitions(warehouse_run_test PRIVATE FL_WAREHOUSE_BINARY="$<TARGET_FILE:forklane-warehouse>")
