# Grasp generation, relevancy-guided selection, place poses and the support plane on the scene
# cloud. PCL (voxel grid, normals, kd-trees, sample_consensus's RANSAC) is private: no header of
# ours includes it, so users compile fast.
find_package(OpenMP REQUIRED COMPONENTS CXX)
add_library(p2a_grasp gripper.cc grasp.cc grasp_cloud.cc hand_search.cc grasp_generator.cc
                      place.cc clusters.cc handover.cc pick_place.cc support_plane.cc)
target_link_libraries(p2a_grasp PUBLIC p2a_common PRIVATE ${PCL_LIBRARIES} OpenMP::OpenMP_CXX)
target_include_directories(p2a_grasp SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(p2a_grasp PRIVATE ${PCL_DEFINITIONS})

# Rendered sim scenes give the tests objects with known parts; the library itself never uses sim.
p2a_test(grasp_test
  SOURCES gripper_test.cc grasp_generator_test.cc grasp_scene_test.cc hand_search_test.cc
          place_test.cc task_planner_test.cc support_plane_test.cc grasp_test_util.cc
  LIBS p2a_grasp p2a_sim p2a_field_rgbd p2a_test_support)
