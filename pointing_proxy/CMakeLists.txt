# The pointing proxy (p2a-proxy): point2act.v1.Pointing in front of an MLLM host or the oracle.

# Backend-independent core: cache, per-host limit, retries, parsing; no gRPC, no HTTP.
add_library(p2a_pointing_core answer_cache.cc host_limiter.cc pointing_core.cc)
target_link_libraries(p2a_pointing_core
  PUBLIC p2a_common absl::synchronization absl::time absl::flat_hash_map
  PRIVATE OpenSSL::Crypto)

add_library(p2a_oracle_backend oracle_backend.cc)
target_link_libraries(p2a_oracle_backend PUBLIC p2a_pointing_core p2a_sim)

add_library(p2a_openai_backend openai_backend.cc)
target_link_libraries(p2a_openai_backend
  PUBLIC p2a_pointing_core
  PRIVATE CURL::libcurl nlohmann_json::nlohmann_json opencv_imgproc)

# The config's oracle backend (oracle_factory.h): made on the simulator, or refused where the
# simulated backends are not built, so that p2a-proxy then links no p2a_sim.
if(P2A_SIM_BACKENDS)
  add_library(p2a_proxy_oracle oracle_factory.cc)
  target_link_libraries(p2a_proxy_oracle
    PUBLIC p2a_pointing_core p2a_proto PRIVATE p2a_oracle_backend)
else()
  add_library(p2a_proxy_oracle no_oracle_factory.cc)
  target_link_libraries(p2a_proxy_oracle PUBLIC p2a_pointing_core p2a_proto)
endif()

# The config uses only proxy_server.h's ServerOptions (a plain struct), so it does not link the
# server: the fuzz build parses configs without gRPC's generated stubs.
add_library(p2a_proxy_config proxy_config.cc)
target_link_libraries(p2a_proxy_config
  PUBLIC p2a_pointing_core p2a_net p2a_proto
  PRIVATE p2a_proxy_oracle p2a_openai_backend)
if(P2A_FUZZ)
  return()
endif()

add_library(p2a_proxy_server proxy_server.cc)
target_link_libraries(p2a_proxy_server
  PUBLIC p2a_pointing_core p2a_net
  PRIVATE p2a_grpc p2a_api_convert gRPC::grpc++_reflection)

add_executable(p2a-proxy proxy_main.cc)
target_link_libraries(p2a-proxy PRIVATE p2a_proxy_config p2a_proxy_server)

p2a_test(pointing_proxy_test
  SOURCES pointing_core_test.cc
  LIBS p2a_pointing_core)

# The openai backend against a fake OpenAI-compatible host on loopback.
add_library(p2a_loopback_http_server testing/loopback_http_server.cc)
target_link_libraries(p2a_loopback_http_server PUBLIC p2a_common absl::synchronization)
p2a_test(openai_backend_test
  SOURCES openai_backend_test.cc
  LIBS p2a_openai_backend p2a_loopback_http_server nlohmann_json::nlohmann_json opencv_imgcodecs)

# The whole proxy in-process on loopback with the oracle, through the generated client stub.
p2a_test(proxy_server_test
  SOURCES proxy_server_test.cc
  LIBS p2a_proxy_config p2a_proxy_server p2a_oracle_backend p2a_grpc p2a_api_convert p2a_sim)
