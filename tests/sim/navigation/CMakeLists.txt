fl_add_test(sim_navigation_test LABEL unit
  SOURCES
    occupancy_grid_test.cc
    astar_test.cc
    local_planner_test.cc
    paper_warehouse_test.cc
    ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc
  LIBS fl_sim_navigation fl_map fl_check)
