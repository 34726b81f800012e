# The warehouse generator (sim/scenarios/generate_warehouse.py) run as a
# command, its maps and orders loaded with the real loaders and planned by the
# real forklane-plan: integration.
# Debian's python3 (make deps) ahead of any other on the PATH.
find_program(FL_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(FL_PYTHON3 python3 REQUIRED)
fl_add_test(generate_warehouse_test LABEL integration SOURCES generate_warehouse_test.cc
            LIBS fl_plan fl_check fl_map absl::strings)
add_dependencies(generate_warehouse_test forklane-plan)
target_compile_definitions(generate_warehouse_test PRIVATE
  FL_PYTHON="${FL_PYTHON3}" FL_PLAN_BINARY="$<TARGET_FILE:forklane-plan>")
