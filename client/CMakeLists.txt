# The client: the C++ client library of the grounding API and the `p2a` command line.
add_library(p2a_client lib/grounding_client.cc)
target_link_libraries(p2a_client PUBLIC p2a_grpc p2a_common PRIVATE p2a_api_convert)

add_library(p2a_cli_commands cli/dataset_commands.cc)
target_link_libraries(p2a_cli_commands PUBLIC p2a_common PRIVATE opencv_core)

add_executable(p2a cli/p2a_main.cc)
target_link_libraries(p2a PRIVATE p2a_cli_commands)
