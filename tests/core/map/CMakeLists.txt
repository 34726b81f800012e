fl_add_test(core_map_test LABEL unit
  SOURCES warehouse_map_test.cc map_json_test.cc movingai_test.cc geometry_test.cc
          dimensions_test.cc
  LIBS fl_map)
