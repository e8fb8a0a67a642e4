# The RGB relevancy field: hash-grid NeRF + relevancy head, CPU and CUDA backends over shared
# per-sample and per-ray numerics (nerf_kernels.h) and shared host code (nerf_host.h). Standard
# library and CUDA only, so that it builds with -DP2A_KERNELS_ONLY=ON for the GPU machine.
add_library(p2a_nerf nerf_setup.cc nerf_host.cc nerf_cpu.cc nerf_eval.cc view_pack.cc
                     field_training.cc)
target_link_libraries(p2a_nerf PUBLIC p2a_kernels)
if(P2A_WITH_CUDA)
  target_sources(p2a_nerf PRIVATE nerf_cuda.cu)
  target_compile_definitions(p2a_nerf PRIVATE P2A_WITH_CUDA)
  # No fused multiply-adds, as the TSDF kernels: the test compares the GPU's gradients with the
  # CPU's, and only the order of the atomic sums should differ.
  target_compile_options(p2a_nerf PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false --extended-lambda>)
endif()

# Finite differences on a tiny model, compositing, and (with a device) CUDA against the CPU.
p2a_test(nerf_kernels_test SOURCES nerf_gradient_test.cc field_training_test.cc LIBS p2a_nerf)
target_link_options(nerf_kernels_test PRIVATE -static-libstdc++ -static-libgcc)

if(NOT P2A_KERNELS_ONLY)
  p2a_test(nerf_lego_test SOURCES nerf_lego_test.cc
           LIBS p2a_nerf p2a_common p2a_test_support opencv_imgproc)
  # The session's RGB field above the kernels: frames and masks in, point cloud and relevancy out.
  add_library(p2a_field_rgb rgb_field.cc)
  target_link_libraries(p2a_field_rgb PUBLIC p2a_nerf p2a_common opencv_imgproc)
  # The simulator renders the test scene (a test-only dependency; the library uses common only).
  p2a_test(field_rgb_test SOURCES rgb_field_test.cc LIBS p2a_field_rgb p2a_sim)
endif()

# Training time of 300 iterations at 4096 rays on a view pack (p2a-bench nerf --pack), with the
# held-out scores, CPU and (where present) CUDA.
# Standard library and CUDA only, static C++ runtime: built here, run on the GPU machine.
add_executable(p2a-nerf-bench nerf_bench_main.cc)
target_link_libraries(p2a-nerf-bench PRIVATE p2a_nerf)
target_link_options(p2a-nerf-bench PRIVATE -static-libstdc++ -static-libgcc)
if(P2A_WITH_CUDA)
  target_compile_definitions(p2a-nerf-bench PRIVATE P2A_WITH_CUDA)
  target_link_libraries(p2a-nerf-bench PRIVATE CUDA::cudart_static)
endif()
