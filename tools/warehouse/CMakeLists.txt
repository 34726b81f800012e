# forklane-warehouse: the whole warehouse on one machine (docs/warehouse-run.md).
# fl_warehouse holds its testable parts (tests/tools/warehouse/). It needs the
# gRPC and REST clients, so it is built with the services only.
if(NOT FL_BUILD_SERVICES)
  return()
endif()

add_library(fl_warehouse STATIC
  executed_plan.cc
  gateway_client.cc
  metrics_text.cc
  ports.cc
  process_supervisor.cc
  run_report.cc
  scenario.cc
  startup_wait.cc
  order_submitter.cc
)
target_link_libraries(fl_warehouse
  PUBLIC fl_plan fl_check fl_map fl_proto fl_sim_vehicle absl::status absl::statusor absl::strings absl::time
  PRIVATE fl_common fl_warnings PkgConfig::HTTPLIB nlohmann_json::nlohmann_json)

add_executable(forklane-warehouse forklane_warehouse.cc)
target_link_libraries(forklane-warehouse PRIVATE fl_warehouse fl_service_common fl_cli fl_warnings absl::flags absl::flat_hash_set
  absl::str_format)
