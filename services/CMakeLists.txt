add_subdirectory(common)
add_subdirectory(routing)
add_subdirectory(allocation)
add_subdirectory(fleet_monitor)
