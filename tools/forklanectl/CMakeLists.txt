add_executable(forklanectl forklanectl.cc)
target_link_libraries(forklanectl PRIVATE fl_service_common fl_cli fl_warnings absl::flags absl::time)
