fl_add_test(sim_vehicle_test LABEL unit
  SOURCES vehicle_test.cc trace_test.cc protective_field_test.cc
  LIBS fl_sim_vehicle fl_routing fl_map)

# CPU per 1000 s of warehouse time (docs/vehicle.md); not a ctest test.
if(FL_BUILD_BENCH)
  add_executable(sim_vehicle_microbench vehicle_microbench.cc)
  target_link_libraries(sim_vehicle_microbench
    PRIVATE fl_sim_vehicle fl_routing fl_map fl_warnings benchmark::benchmark)
  target_compile_definitions(sim_vehicle_microbench PRIVATE FL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
