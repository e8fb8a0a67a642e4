# The scenario library, compiled in so that binaries work from any directory.
file(GLOB p2a_scenario_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/*.json)
set(p2a_embedded_scenarios ${CMAKE_CURRENT_BINARY_DIR}/embedded_scenarios.cc)
add_custom_command(
  OUTPUT ${p2a_embedded_scenarios}
  COMMAND ${CMAKE_COMMAND} "-DINPUTS=${p2a_scenario_files}" -DOUTPUT=${p2a_embedded_scenarios}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_files.cmake
  DEPENDS ${p2a_scenario_files} ${CMAKE_CURRENT_SOURCE_DIR}/embed_files.cmake
  COMMENT "Embedding the scenario library"
  VERBATIM)

# p2a_sim: the simulated world (scenes, renderer, ground truth, oracle MLLM, scenarios, the true
# geometry's judgement of a planned task and of whether a part can be grasped).
add_library(p2a_sim
  graspability.cc
  ground_truth.cc
  oracle.cc
  oracle_eval.cc
  pose_noise.cc
  primitives.cc
  ray_caster.cc
  renderer.cc
  scenario.cc
  scene_model.cc
  task_judge.cc
  texture.cc
  world.cc
  ${p2a_embedded_scenarios}
)
target_link_libraries(p2a_sim PUBLIC p2a_common p2a_proto opencv_core)
if(P2A_FUZZ)
  return()  # the fuzz build needs p2a_sim for the proxy config's oracle backend only
endif()

# The lift check (MuJoCo); absent when MuJoCo is, and p2a-sim then has no lift command.
add_subdirectory(physics)

add_executable(p2a-sim tools/p2a_sim_main.cc tools/contact_sheet.cc tools/render_dataset.cc)
target_link_libraries(p2a-sim PRIVATE p2a_sim opencv_imgproc opencv_imgcodecs
                                      nlohmann_json::nlohmann_json)
if(TARGET p2a_physics)
  target_sources(p2a-sim PRIVATE tools/lift_command.cc)
  target_link_libraries(p2a-sim PRIVATE p2a_physics p2a_api_convert)
  target_compile_definitions(p2a-sim PRIVATE P2A_WITH_PHYSICS)
endif()

p2a_test(sim_test
  SOURCES primitives_test.cc renderer_test.cc scene_test.cc
          ground_truth_test.cc pose_noise_test.cc
          oracle_test.cc library_test.cc world_test.cc graspability_test.cc
  LIBS p2a_sim GTest::gmock)

# make_scenarios.py, run into a temporary folder, writes the committed sim/scenarios/*.json byte
# for byte (the benchmarks read those files; the test never rewrites them). Needs python3 (a
# build-only machine without it, the container images' build stage, does not register it).
find_program(P2A_SCENARIOS_PYTHON3 python3)
if(P2A_SCENARIOS_PYTHON3)
  add_test(NAME scenarios_regenerate
           COMMAND ${P2A_SCENARIOS_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/scenarios_regenerate_test.py
                   ${CMAKE_CURRENT_SOURCE_DIR}/scenarios)
  set_tests_properties(scenarios_regenerate PROPERTIES TIMEOUT 60)
endif()
