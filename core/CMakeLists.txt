# Core libraries, in dependency order. None of them links gRPC or protobuf.
add_subdirectory(common)
add_subdirectory(map)
add_subdirectory(plan)
add_subdirectory(routing)
add_subdirectory(check)
add_subdirectory(allocation)
add_subdirectory(fleet)
