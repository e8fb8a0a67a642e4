# p2a_proto: C++ generated from the project's protobuf schemas. Every schema of the API and of the
# configuration files is listed here, so that one target carries them all.
set(p2a_proto_files
  point2act/v1/scene.proto
)

add_library(p2a_proto ${p2a_proto_files})
target_link_libraries(p2a_proto PUBLIC protobuf::libprotobuf)
target_include_directories(p2a_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET p2a_proto LANGUAGE cpp IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
# Generated code is not ours to warn about.
target_compile_options(p2a_proto PRIVATE -w)
