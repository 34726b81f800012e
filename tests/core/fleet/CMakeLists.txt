fl_add_test(core_fleet_test LABEL unit
  SOURCES
    clock_test.cc
    faults_test.cc
    progress_monitor_test.cc
    supervisor_test.cc
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
  LIBS fl_fleet fl_map fl_check)
