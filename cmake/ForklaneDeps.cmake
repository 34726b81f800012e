# Every dependency comes from Debian 12's archive (see `make deps`).
find_package(absl CONFIG REQUIRED)
find_package(nlohmann_json 3.10 CONFIG REQUIRED)
find_package(Threads REQUIRED)
if(FL_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
endif()
if(FL_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
endif()

if(FL_BUILD_SERVICES)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)
  find_package(prometheus-cpp CONFIG REQUIRED)
  find_package(spdlog CONFIG REQUIRED)
  find_program(FL_GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)
  # The standard health and reflection protos, for the project's own clients.
  find_path(FL_GRPC_PROTO_DIR grpc/health/v1/health.proto PATHS /usr/share/grpc-proto REQUIRED)
  # google/api/annotations.proto (the gateway's REST bindings), from Debian's
  # golang-github-gogo-googleapis-dev, which ships the plain .proto sources.
  find_path(FL_GOOGLEAPIS_PROTO_DIR google/api/annotations.proto
            PATHS /usr/share/gocode/src/github.com/gogo/googleapis REQUIRED)
  find_package(PkgConfig REQUIRED)
  # cpp-httplib is a compiled library: take its flags from pkg-config so the ABI matches.
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  if(FL_BUILD_TESTS)
    find_program(FL_PROMTOOL promtool REQUIRED)  # Debian's prometheus package
  endif()
endif()
