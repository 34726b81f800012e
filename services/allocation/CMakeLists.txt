# The task-allocation service: orders (persisted in SQLite), fleet sizing and
# assignment over gRPC (docs/allocation.md). Needs libsqlite3-dev.
find_package(SQLite3 REQUIRED)

add_library(fl_allocation_service STATIC
  order_store.cc
  convert.cc
  allocation_service.cc
  dispatcher.cc
)
target_link_libraries(fl_allocation_service
  PUBLIC fl_proto fl_service_common fl_allocation fl_routing fl_fleet SQLite::SQLite3
  PRIVATE fl_warnings)
add_library(forklane::allocation_service ALIAS fl_allocation_service)

add_executable(forklane-allocation main.cc)
target_link_libraries(forklane-allocation PRIVATE fl_allocation_service fl_map fl_cli fl_warnings absl::flags)
