# Attacks that once worked against a process of this project, each replayed as a test on
# loopback with bounded loops: a remote crash, a hang, one robot starving or exhausting the
# others, unbounded work from one request. Each test names the attack it replays.

# The grounding server's checks of what a robot sends: far poses, frames past the admitted size,
# unsafe session ids in logs, other robots' session ids, a second server on the port.
p2a_test(server_input_attacks_test
  SOURCES server_input_attacks_test.cc
  LIBS p2a_server_testing p2a_net p2a_grpc p2a_sim p2a_common)

# The viewer and the metrics endpoint: DNS rebinding, cross-origin writes, a flood of refused
# frames in the viewer's journal, metrics off loopback without a token.
p2a_test(viewer_attacks_test
  SOURCES viewer_attacks_test.cc
  LIBS p2a_server_testing p2a_net p2a_sim nlohmann_json::nlohmann_json PkgConfig::httplib)

# The server's sessions: an unanswered AddPrompt (a crash), MLLM text that is not UTF-8 (a hang),
# streams that send nothing, one robot holding every running place.
p2a_test(server_attacks_test
  SOURCES server_attacks_test.cc
  LIBS p2a_server_testing p2a_net p2a_grpc p2a_sim p2a_common)

# The robot agent's service: an anonymous RunTask, a priority above the caller's grant, a
# cancelled call whose arm went on grasping, a second agent on the port.
p2a_test(agent_attacks_test
  SOURCES agent_attacks_test.cc
  LIBS p2a_agent p2a_agent_sim p2a_server_testing p2a_net p2a_grpc p2a_sim p2a_common)

# The pointing proxy: a host body that is not UTF-8, a host reply without end, a PNG bomb, a
# second proxy on a port already served. zlib makes the PNG bomb without its decoded size.
find_package(ZLIB REQUIRED)
p2a_test(proxy_attacks_test
  SOURCES proxy_attacks_test.cc
  LIBS p2a_proxy_server p2a_openai_backend p2a_loopback_http_server p2a_grpc p2a_common
       opencv_imgcodecs ZLIB::ZLIB)
