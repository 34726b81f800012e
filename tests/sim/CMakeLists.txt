fl_add_test(sim_test LABEL unit SOURCES route_follower_test.cc ${PROJECT_SOURCE_DIR}/tests/testing/map_fixtures.cc LIBS fl_sim fl_check)
