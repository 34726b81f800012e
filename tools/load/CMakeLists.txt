# forklane-load: the load-test tool (docs/load-test.md). fl_load holds its
# testable parts (tests/tools/load/). Built with the services only.
if(NOT FL_BUILD_SERVICES)
  return()
endif()

add_library(fl_load STATIC report.cc stats.cc virtual_body.cc virtual_fleet.cc)
target_link_libraries(fl_load
  PUBLIC fl_sim fl_map fl_fleet fl_proto fl_warehouse absl::status absl::statusor absl::strings absl::synchronization absl::time
  PRIVATE fl_common fl_service_common fl_warnings nlohmann_json::nlohmann_json)

add_executable(forklane-load forklane_load.cc)
target_link_libraries(forklane-load PRIVATE fl_load fl_warehouse fl_service_common fl_cli fl_warnings absl::flags
  absl::str_format PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)
