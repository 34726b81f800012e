add_library(fl_plan STATIC
  task_file.cc
  plan_json.cc
  plan_svg.cc
)
target_link_libraries(fl_plan
  PUBLIC fl_map
  PRIVATE fl_warnings nlohmann_json::nlohmann_json)
add_library(forklane::plan ALIAS fl_plan)
