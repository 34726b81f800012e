fl_add_test(core_fleet_test LABEL unit
  SOURCES
    clock_test.cc
    progress_monitor_test.cc
  LIBS fl_fleet)
