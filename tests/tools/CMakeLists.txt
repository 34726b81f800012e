# The tools as commands: integration.
fl_add_test(forklane_plan_test LABEL integration SOURCES forklane_plan_test.cc LIBS fl_plan fl_check fl_map)
add_dependencies(forklane_plan_test forklane-plan)
target_compile_definitions(forklane_plan_test PRIVATE FL_PLAN_BINARY="$<TARGET_FILE:forklane-plan>")

if(FL_BUILD_SERVICES)
  fl_add_test(forklanectl_test LABEL integration SOURCES forklanectl_test.cc LIBS absl::time absl::strings)
  add_dependencies(forklanectl_test forklanectl forklane-routing)
  target_compile_definitions(forklanectl_test PRIVATE
    FL_FORKLANECTL="$<TARGET_FILE:forklanectl>" FL_ROUTING_BINARY="$<TARGET_FILE:forklane-routing>")
endif()
add_subdirectory(warehouse)
add_subdirectory(load)

# --help and --version of every binary (every_binary_test.cc).
set(fl_binaries forklane-plan)
if(FL_BUILD_SERVICES)
  list(APPEND fl_binaries forklanectl forklane-routing forklane-allocation forklane-fleet-monitor
       forklane-gateway forklane-forklift forklane-warehouse forklane-load)
endif()
if(FL_BUILD_BENCH)
  list(APPEND fl_binaries planner_microbench allocation_microbench assignment_microbench fleet_monitor_bench
       mission_stream_bench)
endif()
set(fl_binary_files "")
foreach(b ${fl_binaries})
  list(APPEND fl_binary_files "$<TARGET_FILE:${b}>")
endforeach()
fl_add_test(every_binary_test LABEL integration SOURCES every_binary_test.cc LIBS absl::strings)
add_dependencies(every_binary_test ${fl_binaries})
target_compile_definitions(every_binary_test PRIVATE "FL_BINARIES=\"$<JOIN:${fl_binary_files},:>\"")

# mission_stream_bench and bench/mission_stream.py as commands (docs/benchmarks.md).
if(FL_BUILD_BENCH)
  find_program(FL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
  fl_add_test(mission_stream_bench_test LABEL integration SOURCES mission_stream_bench_test.cc
              LIBS nlohmann_json::nlohmann_json absl::strings)
  add_dependencies(mission_stream_bench_test mission_stream_bench)
  target_compile_definitions(mission_stream_bench_test PRIVATE
    FL_PYTHON="${FL_PYTHON3}" FL_BENCH_BINARY="$<TARGET_FILE:mission_stream_bench>")
endif()
