add_library(fl_service_common STATIC
  background_task.cc
  client.cc
  grpc_status.cc
  logging.cc
  malloc_arenas.cc
  metrics.cc
  route_proto.cc
  server_runner.cc
  worker_pool.cc
  warehouse_clock.cc
)
target_link_libraries(fl_service_common
  PUBLIC fl_common fl_fleet fl_proto gRPC::grpc++ gRPC::grpc++_reflection prometheus-cpp::core
         spdlog::spdlog absl::time PkgConfig::HTTPLIB
  PRIVATE fl_warnings)
add_library(forklane::service_common ALIAS fl_service_common)
