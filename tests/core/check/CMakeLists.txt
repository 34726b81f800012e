fl_add_test(core_check_test LABEL unit SOURCES conflict_checker_test.cc LIBS fl_check)
