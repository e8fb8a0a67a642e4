# p2a_common: geometry, image codecs, data sets, logging. Every component may depend on it; it
# depends on no other component (only p2a_kernels, the portable numerics beneath it).
add_library(p2a_common
  geometry/camera_pose.cc
  geometry/depth_reprojection.cc
  geometry/pinhole_camera.cc
  geometry/point_grid.cc
  geometry/pose_conventions.cc
  geometry/rigid_transform.cc
  geometry/scan_planner.cc
  io/dataset.cc
  io/image_codec.cc
  io/nerfstudio.cc
  io/ply.cc
  pointing/point_parsing.cc
  pointing/relevancy_mask.cc
  util/arg_parser.cc
  util/compute_device.cc
  util/host_port.cc
  util/logging.cc
  util/stop_signals.cc
  util/text_numbers.cc
  util/utf8.cc
  util/work_queue.cc
)
target_include_directories(p2a_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(p2a_common
  PUBLIC p2a_kernels Eigen3::Eigen absl::status absl::statusor absl::strings absl::str_format
         absl::synchronization opencv_core spdlog::spdlog
  PRIVATE opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json
)

# Access control over gRPC: robot tokens and TLS credentials, for servers and clients alike.
add_library(p2a_net net/access.cc)
target_link_libraries(p2a_net PUBLIC gRPC::grpc++ absl::statusor absl::flat_hash_map absl::strings
                              PRIVATE OpenSSL::Crypto)
target_include_directories(p2a_net PUBLIC ${PROJECT_SOURCE_DIR})
if(P2A_FUZZ)
  return()  # the fuzz build needs no test support and builds no unit tests
endif()
add_library(p2a_net_test_support net/self_signed.cc)
target_link_libraries(p2a_net_test_support PUBLIC absl::statusor PRIVATE OpenSSL::Crypto)
target_include_directories(p2a_net_test_support PUBLIC ${PROJECT_SOURCE_DIR})

add_library(p2a_test_support testing/test_data.cc)
target_link_libraries(p2a_test_support PUBLIC p2a_common)
target_compile_definitions(p2a_test_support PRIVATE P2A_DEFAULT_DATA_DIR="${P2A_DEFAULT_DATA_DIR}")

p2a_test(common_test
  SOURCES geometry/rigid_transform_test.cc geometry/pinhole_camera_test.cc
          geometry/pose_conventions_test.cc geometry/scan_planner_test.cc io/image_codec_test.cc
          io/ply_test.cc
          io/dataset_test.cc pointing/point_parsing_test.cc pointing/relevancy_mask_test.cc
          util/arg_parser_test.cc util/host_port_test.cc util/utf8_test.cc
  LIBS p2a_common p2a_test_support opencv_imgcodecs)
