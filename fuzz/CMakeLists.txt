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
