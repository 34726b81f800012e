# The service and its dispatcher in-process on loopback (service);
# AllocationBinaryTest runs the real forklane-allocation (integration).
fl_add_test(allocation_service_test LABEL service INTEGRATION_TESTS "*BinaryTest.*"
  SOURCES allocation_service_test.cc dispatcher_test.cc
  LIBS fl_allocation_service fl_routing_service fl_map PkgConfig::HTTPLIB)
add_dependencies(allocation_service_test forklane-allocation)
target_compile_definitions(allocation_service_test PRIVATE
  FL_ALLOCATION_BINARY="$<TARGET_FILE:forklane-allocation>" FL_PROMTOOL="${FL_PROMTOOL}")

# The SQLite order store alone: no server (unit).
fl_add_test(allocation_order_store_test LABEL unit SOURCES order_store_test.cc LIBS fl_allocation_service)
