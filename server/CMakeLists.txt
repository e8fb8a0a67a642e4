# The grounding server (p2a-server): per-session pipelines, the session store and the gRPC edge.

# The configuration file. It fills in grounding_server.h's option structs (plain, inline) and
# links none of the server, so that the fuzz build parses configs without the pipeline and PCL.
add_library(p2a_server_config service/server_config.cc)
target_link_libraries(p2a_server_config PUBLIC p2a_common p2a_proto p2a_net)
if(P2A_FUZZ)
  return()
endif()

# The scheduler: admission of sessions to a device and the order of their tasks (no gRPC).
add_library(p2a_scheduler scheduler/scheduler.cc)
target_link_libraries(p2a_scheduler
  PUBLIC p2a_common absl::status absl::synchronization absl::time PRIVATE p2a_kernels)
p2a_test(scheduler_test SOURCES scheduler/scheduler_test.cc LIBS p2a_scheduler)

# The session store on disk (--session-dir): protobuf files, written atomically.
add_library(p2a_session_dir session/session_dir.cc)
target_link_libraries(p2a_session_dir PUBLIC p2a_proto PRIVATE p2a_common)

# Per-session pipeline: checks, pointing client interface, fusion, answers. Protobuf messages,
# no gRPC, so that tests drive it in-process.
add_library(p2a_pipeline
  pipeline/frame_check.cc pipeline/pointing_client.cc pipeline/session_memory.cc
  pipeline/session_pipeline.cc pipeline/session_settings.cc)
target_link_libraries(p2a_pipeline
  PUBLIC p2a_scheduler p2a_field_rgbd p2a_field_rgb p2a_field p2a_proto p2a_common p2a_session_dir
         absl::synchronization absl::time
  PRIVATE p2a_api_convert opencv_imgproc)

# The pointing client that talks to p2a-proxy.
add_library(p2a_grpc_pointing_client pipeline/grpc_pointing_client.cc)
target_link_libraries(p2a_grpc_pointing_client PUBLIC p2a_pipeline PRIVATE p2a_grpc p2a_api_convert p2a_net)

# The grasp stage: server/grasp's generator behind the pipeline's GraspPlanner.
add_library(p2a_grasp_planner pipeline/generator_grasp_planner.cc)
target_link_libraries(p2a_grasp_planner PUBLIC p2a_pipeline p2a_grasp PRIVATE p2a_api_convert)

add_library(p2a_session_store session/session_store.cc)
target_link_libraries(p2a_session_store PUBLIC p2a_pipeline)

# The gRPC edge.
add_library(p2a_grounding_server service/grounding_server.cc service/metrics.cc)
target_link_libraries(p2a_grounding_server
  PUBLIC p2a_session_store p2a_pipeline p2a_proto p2a_net
  PRIVATE p2a_grpc gRPC::grpc++_reflection PkgConfig::httplib)

add_executable(p2a-server server_main.cc)
target_link_libraries(p2a-server
  PRIVATE p2a_server_config p2a_grounding_server p2a_grpc_pointing_client p2a_grasp_planner)

# The stack on loopback (proxy with the oracle, server, a pacing client) for tests and benchmarks.
add_library(p2a_server_testing testing/loopback_stack.cc testing/fleet.cc)
target_link_libraries(p2a_server_testing
  PUBLIC p2a_grounding_server p2a_proxy_server p2a_grpc p2a_sim
  PRIVATE p2a_grpc_pointing_client p2a_grasp_planner p2a_oracle_backend p2a_api_convert p2a_net)

# The server end to end, with the proxy's oracle, through the generated client stub.
p2a_test(grounding_server_test
  SOURCES service/grounding_server_test.cc
  LIBS p2a_server_testing p2a_server_config p2a_field_rgbd p2a_api_convert p2a_sim opencv_imgcodecs)

# Faults: proxy restarts, drains, disconnects, the session store over a restart, two servers
# behind one balanced client channel.
p2a_test(faults_test
  SOURCES service/faults_test.cc
  LIBS p2a_server_testing p2a_server_config p2a_client p2a_common p2a_sim)

# Tokens, TLS and session ownership on the server and the proxy.
p2a_test(access_control_test
  SOURCES service/access_control_test.cc
  LIBS p2a_server_testing p2a_net p2a_net_test_support p2a_grpc p2a_sim)

# Many robots at once on one server, admission refusals with their retry hint, the scheduler's
# config.
p2a_test(multi_robot_test
  SOURCES service/multi_robot_test.cc
  LIBS p2a_server_testing p2a_server_config p2a_net p2a_grpc p2a_sim)

# The Prometheus metrics, counted and served.
p2a_test(metrics_test
  SOURCES service/metrics_test.cc
  LIBS p2a_server_testing p2a_sim PkgConfig::httplib)

p2a_test(session_pipeline_test
  SOURCES pipeline/session_pipeline_test.cc
  LIBS p2a_pipeline p2a_server_testing p2a_sim)
p2a_test(session_store_test SOURCES session/session_store_test.cc LIBS p2a_session_store)
p2a_test(session_dir_test
  SOURCES session/session_dir_test.cc
  LIBS p2a_session_dir p2a_session_store p2a_server_testing p2a_common p2a_sim)
