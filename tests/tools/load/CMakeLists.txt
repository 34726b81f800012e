# forklane-load: the pure parts of fl_load (unit: the virtual body, the
# statistics and metric parsing), the /proc look-up (service), and a short
# real load run of the whole
# warehouse (integration: LoadRunTest).
if(NOT FL_BUILD_SERVICES)
  return()
endif()

fl_add_test(load_test LABEL unit
  SOURCES
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
    stats_test.cc
    virtual_body_test.cc
    virtual_fleet_test.cc
  LIBS fl_load fl_routing fl_check)

# The /proc look-up of a process by its port, on a loopback socket of its own (service).
fl_add_test(load_proc_test LABEL service SOURCES proc_test.cc LIBS fl_load)

fl_add_test(load_run_test LABEL integration SOURCES load_run_test.cc LIBS absl::strings absl::time nlohmann_json::nlohmann_json)
add_dependencies(load_run_test forklane-load forklane-warehouse)
foreach(binary forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway)
  add_dependencies(load_run_test ${binary})
endforeach()
target_compile_definitions(load_run_test PRIVATE
  FL_WAREHOUSE_BINARY="$<TARGET_FILE:forklane-warehouse>" FL_LOAD_BINARY="$<TARGET_FILE:forklane-load>")
