fl_add_test(core_allocation_test LABEL unit
  SOURCES order_test.cc fleet_sizing_test.cc allocator_test.cc sparse_assignment_test.cc depot_test.cc
  LIBS fl_allocation)
