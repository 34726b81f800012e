# forklane-warehouse: unit tests of fl_warehouse, CLI tests with stand-in
# services, and the end-to-end run of the paper's scenario on the real
# binaries (WarehouseRunTest).
if(NOT FL_BUILD_SERVICES)
  return()
endif()

fl_add_test(warehouse_test
  SOURCES
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
    executed_plan_test.cc
    gateway_client_test.cc
    metrics_text_test.cc
    ports_test.cc
    process_supervisor_test.cc
    run_report_test.cc
    scenario_test.cc
  LIBS fl_warehouse fl_routing fl_check PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)

fl_add_test(warehouse_cli_test SOURCES warehouse_cli_test.cc LIBS absl::strings absl::time)
add_dependencies(warehouse_cli_test forklane-warehouse)
target_compile_definitions(warehouse_cli_test PRIVATE FL_WAREHOUSE_BINARY="$<TARGET_FILE:forklane-warehouse>")

fl_add_test(warehouse_run_test SOURCES warehouse_run_test.cc LIBS fl_plan absl::strings)
add_dependencies(warehouse_run_test forklane-warehouse)
foreach(binary forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway forklane-forklift)
  if(TARGET ${binary})
    add_dependencies(warehouse_run_test ${binary})
  endif()
endforeach()
target_compile_definitions(warehouse_run_test PRIVATE FL_WAREHOUSE_BINARY="$<TARGET_FILE:forklane-warehouse>")
