add_library(fl_map STATIC
  warehouse_map.cc
  map_json.cc
  movingai.cc
  geometry.cc
)
target_link_libraries(fl_map
  PUBLIC fl_common absl::flat_hash_map
  PRIVATE fl_warnings nlohmann_json::nlohmann_json)
add_library(forklane::map ALIAS fl_map)
