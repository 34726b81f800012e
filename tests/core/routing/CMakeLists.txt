fl_add_test(core_routing_test LABEL unit
  SOURCES
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
    reservation_table_test.cc
    sipp_planner_test.cc
    fleet_planner_test.cc
    replan_test.cc
    oracle_test.cc
    optimality_test.cc
  LIBS fl_routing fl_check)
