# The service in-process on loopback (service); RoutingBinaryTest runs the
# real forklane-routing (integration), as does the reflection test.
fl_add_test(routing_service_test LABEL service INTEGRATION_TESTS "*BinaryTest.*"
  SOURCES routing_service_test.cc
  LIBS fl_routing_service fl_check fl_map PkgConfig::HTTPLIB)
add_dependencies(routing_service_test forklane-routing)
target_compile_definitions(routing_service_test PRIVATE
  FL_ROUTING_BINARY="$<TARGET_FILE:forklane-routing>" FL_PROMTOOL="${FL_PROMTOOL}")

fl_add_test(routing_reflection_test LABEL integration SOURCES routing_reflection_test.cc LIBS fl_reflection_client fl_proto fl_service_common)
add_dependencies(routing_reflection_test forklane-routing)
target_compile_definitions(routing_reflection_test PRIVATE FL_ROUTING_BINARY="$<TARGET_FILE:forklane-routing>")
