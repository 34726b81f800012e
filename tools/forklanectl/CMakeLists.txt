add_executable(forklanectl forklanectl.cc)
target_link_libraries(forklanectl PRIVATE fl_proto fl_cli fl_warnings absl::flags absl::time)
