add_library(fl_routing_service STATIC
  convert.cc
  routing_service.cc
)
target_link_libraries(fl_routing_service
  PUBLIC fl_proto fl_service_common fl_routing
  PRIVATE fl_warnings)
add_library(forklane::routing_service ALIAS fl_routing_service)

add_executable(forklane-routing main.cc)
target_link_libraries(forklane-routing PRIVATE fl_routing_service fl_map fl_cli fl_warnings absl::flags)
