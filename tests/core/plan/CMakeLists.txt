fl_add_test(core_plan_test LABEL unit
  SOURCES task_file_test.cc plan_json_test.cc plan_svg_test.cc
  LIBS fl_plan)
