# Task allocation core: orders (their rules and lifecycle), fleet sizing,
# assignment and the depot rule (docs/allocation.md). Independent of
# core/routing: travel times come in as a function.
add_library(fl_allocation STATIC
  order.cc
  fleet_sizing.cc
  allocator.cc
  sparse_assignment.cc
  depot.cc
)
target_link_libraries(fl_allocation
  PUBLIC fl_map fl_common absl::btree absl::flat_hash_map absl::flat_hash_set absl::status
         absl::statusor absl::strings
  PRIVATE fl_warnings)
add_library(forklane::allocation ALIAS fl_allocation)
