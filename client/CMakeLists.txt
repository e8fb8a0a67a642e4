# The client: the `p2a` command line (and, from the gRPC API on, the C++ client library).
add_library(p2a_cli_commands cli/dataset_commands.cc)
target_link_libraries(p2a_cli_commands PUBLIC p2a_common PRIVATE opencv_core)

add_executable(p2a cli/p2a_main.cc)
target_link_libraries(p2a PRIVATE p2a_cli_commands)
