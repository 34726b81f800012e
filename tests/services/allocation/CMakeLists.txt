fl_add_test(allocation_service_test SOURCES allocation_service_test.cc dispatcher_test.cc order_store_test.cc
  LIBS fl_allocation_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(allocation_service_test forklane-allocation)
target_compile_definitions(allocation_service_test PRIVATE
  FL_ALLOCATION_BINARY="$<TARGET_FILE:forklane-allocation>" FL_PROMTOOL="${FL_PROMTOOL}")
