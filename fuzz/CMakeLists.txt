# libFuzzer targets (P2A_FUZZ=ON with clang; docs/FUZZING.md). Each is registered with ctest as a
# bounded run from its seed corpus, so that `ctest` in the fuzz build fails on a crash.
set(P2A_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzz target runs under ctest")

# p2a_fuzzer(NAME LIBS lib1 lib2): NAME.cc linked with libFuzzer's main, run by ctest on a copy
# of fuzz/corpus/NAME (new inputs go to the build directory, not the repository).
function(p2a_fuzzer name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME ${name}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer $<TARGET_FILE:${name}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_BINARY_DIR}/runs/${name}
                   ${P2A_FUZZ_SECONDS})
endfunction()

p2a_fuzzer(point_parsing_fuzzer LIBS p2a_common)
p2a_fuzzer(openai_reply_fuzzer LIBS p2a_openai_backend)
p2a_fuzzer(image_codec_fuzzer LIBS p2a_common opencv_core)
p2a_fuzzer(config_fuzzer LIBS p2a_server_config p2a_proxy_config)

# The robot agent's RunTask request checks. robot_agent/ is not part of the fuzz build, so the one
# file they live in is compiled here, with the messages and p2a_common only.
add_library(p2a_agent_request_fuzz ${PROJECT_SOURCE_DIR}/robot_agent/task_request.cc)
target_link_libraries(p2a_agent_request_fuzz PUBLIC p2a_common p2a_proto)
p2a_fuzzer(agent_request_fuzzer LIBS p2a_agent_request_fuzz)

# The Ground stream against a whole p2a-server in-process. The fuzz build's server/ and proto/
# stop at the config parsers, so the server's libraries (and the gRPC stubs of grounding.proto)
# are compiled here, instrumented like the rest. The viewer's page is not embedded: the target
# starts no viewer, so its asset table is empty.
set(p2a_fuzz_grpc_out ${CMAKE_CURRENT_BINARY_DIR}/grpc)
set(p2a_fuzz_grpc_stem ${p2a_fuzz_grpc_out}/point2act/v1/grounding.grpc.pb)
add_custom_command(
  OUTPUT ${p2a_fuzz_grpc_stem}.h ${p2a_fuzz_grpc_stem}.cc
  COMMAND ${CMAKE_COMMAND} -E make_directory ${p2a_fuzz_grpc_out}
  COMMAND protobuf::protoc -I ${PROJECT_SOURCE_DIR}/proto --grpc_out=${p2a_fuzz_grpc_out}
          --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
          ${PROJECT_SOURCE_DIR}/proto/point2act/v1/grounding.proto
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/point2act/v1/grounding.proto
  VERBATIM)
add_library(p2a_ground_fuzz_grpc ${p2a_fuzz_grpc_stem}.cc)
target_link_libraries(p2a_ground_fuzz_grpc PUBLIC p2a_proto gRPC::grpc++)
target_include_directories(p2a_ground_fuzz_grpc PUBLIC ${p2a_fuzz_grpc_out})
target_compile_options(p2a_ground_fuzz_grpc PRIVATE -w)
find_package(PkgConfig REQUIRED)
pkg_check_modules(httplib REQUIRED IMPORTED_TARGET cpp-httplib)
set(p2a_no_viewer_assets ${CMAKE_CURRENT_BINARY_DIR}/no_viewer_assets.cc)
file(GENERATE OUTPUT ${p2a_no_viewer_assets} CONTENT
"#include \"server/viewer/viewer_server.h\"
namespace p2a::server {
const std::vector<ViewerAsset>& ViewerAssets() {
  static const std::vector<ViewerAsset> assets;
  return assets;
}
}  // namespace p2a::server
")
set(p2a_src ${PROJECT_SOURCE_DIR})
add_library(p2a_ground_fuzz_server
  ${p2a_src}/proto/api_convert.cc
  ${p2a_src}/server/field/answer.cc
  ${p2a_src}/server/field/single_view.cc
  ${p2a_src}/server/field/tsdf/frame_pack.cc
  ${p2a_src}/server/field/tsdf/rgbd_field.cc
  ${p2a_src}/server/field/tsdf/surface_extraction.cc
  ${p2a_src}/server/field/tsdf/tsdf_fusion_cpu.cc
  ${p2a_src}/server/field/nerf/field_training.cc
  ${p2a_src}/server/field/nerf/nerf_cpu.cc
  ${p2a_src}/server/field/nerf/nerf_eval.cc
  ${p2a_src}/server/field/nerf/nerf_host.cc
  ${p2a_src}/server/field/nerf/nerf_setup.cc
  ${p2a_src}/server/field/nerf/rgb_field.cc
  ${p2a_src}/server/field/nerf/view_pack.cc
  ${p2a_src}/server/pipeline/frame_check.cc
  ${p2a_src}/server/pipeline/grounding_method.cc
  ${p2a_src}/server/pipeline/pointing_client.cc
  ${p2a_src}/server/pipeline/session_memory.cc
  ${p2a_src}/server/pipeline/session_export.cc
  ${p2a_src}/server/pipeline/session_journal.cc
  ${p2a_src}/server/pipeline/session_pipeline.cc
  ${p2a_src}/server/pipeline/session_settings.cc
  ${p2a_src}/server/scheduler/scheduler.cc
  ${p2a_src}/server/service/grounding_server.cc
  ${p2a_src}/server/session/grounding_core.cc
  ${p2a_src}/server/session/metrics.cc
  ${p2a_src}/server/session/session_dir.cc
  ${p2a_src}/server/session/session_store.cc
  ${p2a_src}/server/viewer/viewer_server.cc
  ${p2a_no_viewer_assets})
target_link_libraries(p2a_ground_fuzz_server
  PUBLIC p2a_ground_fuzz_grpc p2a_proto p2a_common p2a_net gRPC::grpc++_reflection
         absl::synchronization absl::time
  PRIVATE opencv_imgproc nlohmann_json::nlohmann_json PkgConfig::httplib)
p2a_fuzzer(ground_stream_fuzzer LIBS p2a_ground_fuzz_server p2a_common)
