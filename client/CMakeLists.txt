# The client: the C++ client library of the grounding and agent APIs and the `p2a` command line.
add_library(p2a_client
  lib/command_line.cc lib/grounding_client.cc lib/ground_capture.cc lib/agent_client.cc
  lib/server_target.cc)
target_link_libraries(p2a_client PUBLIC p2a_grpc p2a_common p2a_net PRIVATE p2a_api_convert)

add_library(p2a_cli_commands
  cli/dataset_commands.cc cli/ground_command.cc cli/ground_outputs.cc cli/progress.cc)
target_link_libraries(p2a_cli_commands
  PUBLIC p2a_common p2a_proto opencv_core
  PRIVATE p2a_client opencv_imgproc opencv_imgcodecs)

add_executable(p2a cli/p2a_main.cc)
target_link_libraries(p2a PRIVATE p2a_cli_commands)

# The library and `p2a ground` against the proxy (oracle) and server on loopback, on a rendered
# simulated data set; an agent served in-process for `p2a ground --agent`.
p2a_test(client_test
  SOURCES ground_test.cc
  LIBS p2a_client p2a_cli_commands p2a_server_testing p2a_agent p2a_agent_sim p2a_sim
       p2a_api_convert opencv_imgcodecs)

# p2a-health: a grpc.health.v1 check of a server, the health check of the container images.
add_executable(p2a-health health/health_main.cc)
target_link_libraries(p2a-health PRIVATE p2a_health_grpc p2a_common)

# The Python client's generated stubs (client/python); the Node client loads proto/ at run time.
add_subdirectory(python)
