# p2a_proto: C++ generated from the project's protobuf schemas. Every schema of the API and of the
# configuration files is listed here, so that one target carries them all.
set(p2a_proto_files
  point2act/v1/types.proto
  point2act/v1/scene.proto
  point2act/v1/grounding.proto
  point2act/v1/pointing.proto
  point2act/v1/pointing_proxy_config.proto
  point2act/v1/agent.proto
  point2act/v1/grounding_server_config.proto
)

add_library(p2a_proto ${p2a_proto_files})
target_link_libraries(p2a_proto PUBLIC protobuf::libprotobuf)
target_include_directories(p2a_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET p2a_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours to warn about.
target_compile_options(p2a_proto PRIVATE -w)
if(P2A_FUZZ)
  return()  # the fuzzed config parsers need the messages only
endif()

# p2a_grpc: the gRPC services' stubs (the messages are in p2a_proto), apart so that what needs
# only the messages (sim, scene files) does not link gRPC.
set(p2a_service_files
  point2act/v1/grounding.proto
  point2act/v1/pointing.proto
  point2act/v1/agent.proto
)
add_library(p2a_grpc ${p2a_service_files})
target_link_libraries(p2a_grpc PUBLIC p2a_proto gRPC::grpc++)
protobuf_generate(TARGET p2a_grpc LANGUAGE grpc IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR}
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
target_compile_options(p2a_grpc PRIVATE -w)

# API messages <-> common geometry, with the API's checks (for the services and their clients).
add_library(p2a_api_convert ${CMAKE_CURRENT_SOURCE_DIR}/api_convert.cc)
target_link_libraries(p2a_api_convert PUBLIC p2a_proto p2a_common)

# grpc.health.v1's client stubs, from Debian's grpc-proto, for p2a-health (the containers'
# health checks). The services serve it through gRPC's default health service.
set(p2a_grpc_proto_dir /usr/share/grpc-proto)
find_file(P2A_GRPC_HEALTH_PROTO grpc/health/v1/health.proto PATHS ${p2a_grpc_proto_dir}
          NO_DEFAULT_PATH REQUIRED)
set(p2a_health_out ${CMAKE_CURRENT_BINARY_DIR}/health)
set(p2a_health_stem ${p2a_health_out}/grpc/health/v1/health)
add_custom_command(
  OUTPUT ${p2a_health_stem}.pb.h ${p2a_health_stem}.pb.cc ${p2a_health_stem}.grpc.pb.h
         ${p2a_health_stem}.grpc.pb.cc
  COMMAND ${CMAKE_COMMAND} -E make_directory ${p2a_health_out}
  COMMAND protobuf::protoc -I ${p2a_grpc_proto_dir} --cpp_out=${p2a_health_out}
          --grpc_out=${p2a_health_out}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${P2A_GRPC_HEALTH_PROTO}
  DEPENDS ${P2A_GRPC_HEALTH_PROTO}
  VERBATIM)
add_library(p2a_health_grpc ${p2a_health_stem}.pb.cc ${p2a_health_stem}.grpc.pb.cc)
target_link_libraries(p2a_health_grpc PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(p2a_health_grpc PUBLIC ${p2a_health_out})
target_compile_options(p2a_health_grpc PRIVATE -w)
