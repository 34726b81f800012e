add_library(fl_fleet_monitor_service STATIC
  fleet_monitor_service.cc
  convert.cc
  grpc_ports.cc
  session_registry.cc
)
target_link_libraries(fl_fleet_monitor_service
  PUBLIC fl_proto fl_service_common fl_fleet
  PRIVATE fl_warnings)
add_library(forklane::fleet_monitor_service ALIAS fl_fleet_monitor_service)

add_executable(forklane-fleet-monitor main.cc)
target_link_libraries(forklane-fleet-monitor PRIVATE fl_fleet_monitor_service fl_map fl_cli fl_warnings absl::flags)
