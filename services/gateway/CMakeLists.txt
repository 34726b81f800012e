# The gateway: the public API (gRPC and REST/JSON with SSE) in front of
# task allocation, the fleet monitor and routing (docs/api.md).
add_library(fl_gateway_service STATIC
  convert.cc
  event_hub.cc
  gateway_service.cc
  rest_server.cc
)
target_link_libraries(fl_gateway_service
  PUBLIC fl_proto fl_service_common fl_fleet PkgConfig::HTTPLIB absl::random_random
  PRIVATE fl_warnings)
add_library(forklane::gateway_service ALIAS fl_gateway_service)

add_executable(forklane-gateway main.cc)
target_link_libraries(forklane-gateway PRIVATE fl_gateway_service fl_cli fl_warnings absl::flags)
