# p2a_physics: the lift check of grasps in MuJoCo (Debian's libmujoco-dev). Optional: without
# MuJoCo the rest of the project builds and p2a-sim has no lift command.
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(MUJOCO_LIBRARY mujoco)
if(NOT MUJOCO_INCLUDE_DIR OR NOT MUJOCO_LIBRARY)
  message(STATUS "MuJoCo not found (apt-get install libmujoco-dev): p2a_physics is skipped")
  return()
endif()

add_library(p2a_physics lift_check.cc mjcf_scene.cc)
target_include_directories(p2a_physics PRIVATE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(p2a_physics PUBLIC p2a_sim PRIVATE ${MUJOCO_LIBRARY} spdlog::spdlog)

p2a_test(physics_test SOURCES lift_check_test.cc LIBS p2a_physics GTest::gmock)
