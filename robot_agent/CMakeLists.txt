# The robot agent's hardware layer: camera and arm interfaces, simulated backends, the grasp
# executor and hand-eye calibration.
add_library(p2a_agent_hw camera/sim_camera.cc arm/sim_arm.cc executor.cc)
target_link_libraries(p2a_agent_hw PUBLIC p2a_common p2a_sim p2a_api_convert)

# Real backends build only where their (non-Debian) libraries are found.
find_package(realsense2 QUIET)
if(realsense2_FOUND)
  message(STATUS "librealsense2 found: building the RealSense camera backend")
else()
  message(STATUS "librealsense2 not found: the RealSense camera backend is not built")
endif()
find_package(Franka 0.9 QUIET)
if(Franka_FOUND)
  message(STATUS "libfranka found: building the Franka Panda arm backend")
else()
  message(STATUS "libfranka not found: the Franka Panda arm backend is not built")
endif()

# The agent: scan, stream to the grounding server, execute.
add_library(p2a_agent agent.cc agent_service.cc)
target_link_libraries(p2a_agent PUBLIC p2a_agent_hw p2a_client p2a_scan_planner)

p2a_test(agent_test SOURCES agent_hw_test.cc LIBS p2a_agent_hw)

add_executable(p2a-agent agent_main.cc)
target_link_libraries(p2a-agent PRIVATE p2a_agent)
# In simulation the gripper's outcome comes from the MuJoCo lift check, where MuJoCo is found.
if(TARGET p2a_physics)
  target_link_libraries(p2a-agent PRIVATE p2a_physics)
  target_compile_definitions(p2a-agent PRIVATE P2A_WITH_PHYSICS)
endif()

# Agent, server and proxy on loopback: the executed grasp closes on the prompt's part.
p2a_test(agent_e2e_test
  SOURCES agent_e2e_test.cc
  LIBS p2a_agent p2a_server_testing p2a_api_convert p2a_sim)
