# p2a-bench: the project's benchmarks as subcommands; bench/RESULTS.md records their numbers.
add_executable(p2a-bench p2a_bench_main.cc render_bench.cc oracle_bench.cc localization_bench.cc
               fusion_bench.cc nerf_bench.cc grasp_bench.cc pipeline_bench.cc load_bench.cc tasks_bench.cc sim_scan.cc chart.cc)
target_link_libraries(p2a-bench PRIVATE p2a_bench_world p2a_bench_seeds p2a_sim p2a_field_rgbd p2a_field_rgb p2a_grasp p2a_server_testing
                                        p2a_offline_grounding
                                        p2a_grasp_planner p2a_grpc
                                        p2a_api_convert nlohmann_json::nlohmann_json
                                        opencv_imgproc opencv_imgcodecs)
target_compile_definitions(p2a-bench PRIVATE P2A_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The simulated world the benchmarks run in, from their command lines.
add_library(p2a_bench_world world_options.cc)
target_link_libraries(p2a_bench_world PUBLIC p2a_sim nlohmann_json::nlohmann_json)
p2a_test(world_options_test SOURCES world_options_test.cc LIBS p2a_bench_world)
target_compile_definitions(world_options_test PRIVATE P2A_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Benchmarks over several seeds, each number's mean and spread.
add_library(p2a_bench_seeds seeds.cc bench_util.cc)
target_link_libraries(p2a_bench_seeds PUBLIC p2a_common nlohmann_json::nlohmann_json)
p2a_test(seeds_test SOURCES seeds_test.cc LIBS p2a_bench_seeds)

# How the grasp benchmark judges a trial (Object / Part / Lift, the failure's kind).
add_library(p2a_grasp_outcome grasp_outcome.cc)
target_link_libraries(p2a_grasp_outcome PUBLIC p2a_sim)
p2a_test(grasp_outcome_test SOURCES grasp_outcome_test.cc LIBS p2a_grasp_outcome)

# The grasp benchmark executes grasps in the MuJoCo lift check, which is optional.
if(TARGET p2a_physics)
  target_sources(p2a-bench PRIVATE grasp_success_bench.cc)
  target_link_libraries(p2a-bench PRIVATE p2a_grasp_outcome p2a_physics p2a_pipeline)
  target_compile_definitions(p2a-bench PRIVATE P2A_WITH_PHYSICS)
endif()
