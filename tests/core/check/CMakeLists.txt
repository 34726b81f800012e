fl_add_test(core_check_test SOURCES conflict_checker_test.cc LIBS fl_check)
