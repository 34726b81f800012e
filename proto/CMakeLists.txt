# fl_proto: every .proto of the project (plus the standard health and
# reflection protos, for the project's own clients), generated once per build.
set(FL_PROTO_FILES
  forklane/common/v1/warehouse.proto
  forklane/routing/v1/routing_service.proto
  forklane/allocation/v1/allocation_service.proto
  forklane/fleet/v1/fleet_monitor_service.proto
  forklane/gateway/v1/gateway_service.proto
)
# The standard protos live outside the source tree (Debian's grpc-proto), where
# protobuf_generate cannot place their outputs: generate them explicitly.
foreach(rel google/api/http google/api/annotations)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${rel})
  add_custom_command(
    OUTPUT ${out}.pb.cc ${out}.pb.h
    COMMAND protobuf::protoc -I ${FL_GOOGLEAPIS_PROTO_DIR} --cpp_out ${CMAKE_CURRENT_BINARY_DIR}
            ${FL_GOOGLEAPIS_PROTO_DIR}/${rel}.proto
    DEPENDS ${FL_GOOGLEAPIS_PROTO_DIR}/${rel}.proto
    COMMENT "Generating C++ for ${rel}.proto")
endforeach()
set(FL_GOOGLEAPIS_SRCS ${CMAKE_CURRENT_BINARY_DIR}/google/api/http.pb.cc
                       ${CMAKE_CURRENT_BINARY_DIR}/google/api/annotations.pb.cc)
foreach(rel grpc/health/v1/health grpc/reflection/v1alpha/reflection)
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${rel})
  add_custom_command(
    OUTPUT ${out}.pb.cc ${out}.pb.h ${out}.grpc.pb.cc ${out}.grpc.pb.h
    COMMAND protobuf::protoc -I ${FL_GRPC_PROTO_DIR} --cpp_out ${CMAKE_CURRENT_BINARY_DIR}
            --grpc_out ${CMAKE_CURRENT_BINARY_DIR} --plugin=protoc-gen-grpc=${FL_GRPC_CPP_PLUGIN}
            ${FL_GRPC_PROTO_DIR}/${rel}.proto
    DEPENDS ${FL_GRPC_PROTO_DIR}/${rel}.proto
    COMMENT "Generating C++ for ${rel}.proto")
endforeach()
set(FL_HEALTH_SRCS ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1/health.pb.cc
                   ${CMAKE_CURRENT_BINARY_DIR}/grpc/health/v1/health.grpc.pb.cc)
add_library(fl_proto STATIC ${FL_PROTO_FILES} ${FL_HEALTH_SRCS} ${FL_GOOGLEAPIS_SRCS})
target_link_libraries(fl_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(fl_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET fl_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} ${FL_GOOGLEAPIS_PROTO_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET fl_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=${FL_GRPC_CPP_PLUGIN}"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} ${FL_GOOGLEAPIS_PROTO_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours to warn about.
target_compile_options(fl_proto PRIVATE -w)
add_library(forklane::proto ALIAS fl_proto)

# A reflection client, for tests and tools only: libgrpc++_reflection (linked
# by every server) already holds these descriptors, so the two must never
# meet in one process.
add_library(fl_reflection_client STATIC
  ${CMAKE_CURRENT_BINARY_DIR}/grpc/reflection/v1alpha/reflection.pb.cc
  ${CMAKE_CURRENT_BINARY_DIR}/grpc/reflection/v1alpha/reflection.grpc.pb.cc)
target_link_libraries(fl_reflection_client PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(fl_reflection_client SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_compile_options(fl_reflection_client PRIVATE -w)
