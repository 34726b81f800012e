configure_file(version.cc.in ${CMAKE_CURRENT_BINARY_DIR}/version.cc @ONLY)
add_library(fl_common STATIC
  ${CMAKE_CURRENT_BINARY_DIR}/version.cc
  json_reader.cc
)
target_link_libraries(fl_common
  PUBLIC fl_options absl::status absl::statusor absl::strings nlohmann_json::nlohmann_json
  PRIVATE fl_warnings)
add_library(forklane::common ALIAS fl_common)

# Command-line handling of every binary (absl flags).
add_library(fl_cli STATIC cli.cc)
target_link_libraries(fl_cli
  PUBLIC fl_common absl::flags absl::flags_parse absl::flags_usage
  PRIVATE fl_warnings absl::synchronization)
