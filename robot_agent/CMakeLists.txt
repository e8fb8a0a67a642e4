# The robot agent's hardware layer: camera and arm interfaces, the grasp executor and hand-eye
# calibration. No simulator: the hardware p2a-agent links this and not p2a_sim.
add_library(p2a_agent_hw arm/cartesian_motion.cc executor.cc)
target_link_libraries(p2a_agent_hw PUBLIC p2a_common p2a_api_convert)

# The simulated camera and arm (renderer, pose and depth noise), for tests and the simulated
# p2a-agent.
add_library(p2a_agent_sim camera/sim_camera.cc arm/sim_arm.cc)
target_link_libraries(p2a_agent_sim PUBLIC p2a_agent_hw p2a_sim)

# Real backends build only where their (non-Debian) libraries are found: give CMake their
# install prefix, e.g. -DCMAKE_PREFIX_PATH=/opt/librealsense;/opt/libfranka.
find_package(realsense2 QUIET)
if(realsense2_FOUND)
  message(STATUS "librealsense2 ${realsense2_VERSION} found: building the RealSense camera backend")
  add_library(p2a_agent_realsense camera/realsense_camera.cc)
  target_link_libraries(p2a_agent_realsense PUBLIC p2a_agent_hw realsense2::realsense2)
  target_compile_definitions(p2a_agent_realsense PUBLIC P2A_WITH_REALSENSE)
  p2a_test(realsense_camera_test SOURCES camera/realsense_camera_test.cc LIBS p2a_agent_realsense)
else()
  message(STATUS "librealsense2 not found: the RealSense camera backend is not built")
endif()
find_package(Franka 0.9 QUIET)
if(Franka_FOUND)
  message(STATUS "libfranka ${Franka_VERSION} found: building the Franka Panda arm backend")
  add_library(p2a_agent_franka arm/franka_arm.cc)
  target_link_libraries(p2a_agent_franka PUBLIC p2a_agent_hw Franka::Franka)
  target_compile_definitions(p2a_agent_franka PUBLIC P2A_WITH_FRANKA)
else()
  message(STATUS "libfranka not found: the Franka Panda arm backend is not built")
endif()

# The checks of an Agent.RunTask request: messages and p2a_common only, for the fuzz build too
# (fuzz/CMakeLists.txt compiles task_request.cc itself there).
add_library(p2a_agent_request task_request.cc)
target_link_libraries(p2a_agent_request PUBLIC p2a_common p2a_proto)

# The agent: scan, stream to the grounding server, execute.
add_library(p2a_agent agent.cc agent_service.cc)
target_link_libraries(p2a_agent PUBLIC p2a_agent_hw p2a_client p2a_agent_request
                                       p2a_net p2a_grpc)

p2a_test(agent_test SOURCES agent_hw_test.cc LIBS p2a_agent_sim)
p2a_test(agent_service_test SOURCES agent_service_test.cc LIBS p2a_agent p2a_agent_sim p2a_net)

add_executable(p2a-agent agent_main.cc)
target_link_libraries(p2a-agent PRIVATE p2a_agent)
foreach(backend p2a_agent_realsense p2a_agent_franka)
  if(TARGET ${backend})
    target_link_libraries(p2a-agent PRIVATE ${backend})
  endif()
endforeach()
# The simulated robot behind --camera sim and --arm sim (sim_backends.h), or its refusal.
if(P2A_SIM_BACKENDS)
  target_sources(p2a-agent PRIVATE sim_backends.cc)
  target_link_libraries(p2a-agent PRIVATE p2a_agent_sim)
  # In simulation the gripper's outcome comes from the MuJoCo lift check, where MuJoCo is found.
  if(TARGET p2a_physics)
    target_link_libraries(p2a-agent PRIVATE p2a_physics)
    target_compile_definitions(p2a-agent PRIVATE P2A_WITH_PHYSICS)
  endif()
else()
  target_sources(p2a-agent PRIVATE no_sim_backends.cc)
endif()

# Agent, server and proxy on loopback: the executed grasp closes on the prompt's part.
p2a_test(agent_e2e_test
  SOURCES agent_e2e_test.cc
  LIBS p2a_agent p2a_agent_sim p2a_server_testing p2a_api_convert p2a_sim)
