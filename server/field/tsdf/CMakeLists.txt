# TSDF + relevancy fusion: CPU and CUDA backends over shared per-voxel numerics. Standard library
# and CUDA only, so that it builds with -DP2A_KERNELS_ONLY=ON for the GPU machine.
add_library(p2a_tsdf tsdf_fusion_cpu.cc frame_pack.cc)
target_link_libraries(p2a_tsdf PUBLIC p2a_kernels)
if(P2A_WITH_CUDA)
  target_sources(p2a_tsdf PRIVATE tsdf_fusion.cu)
  target_compile_definitions(p2a_tsdf PRIVATE P2A_WITH_CUDA)
  # No fused multiply-adds: the GPU then computes exactly what the CPU does (tested voxel by voxel).
  target_compile_options(p2a_tsdf PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false --extended-lambda>)
endif()

p2a_test(tsdf_fusion_test SOURCES tsdf_fusion_test.cc LIBS p2a_tsdf)
target_link_options(tsdf_fusion_test PRIVATE -static-libstdc++ -static-libgcc)

add_executable(p2a-fusion-bench fusion_bench_main.cc)
target_link_libraries(p2a-fusion-bench PRIVATE p2a_tsdf)
target_link_options(p2a-fusion-bench PRIVATE -static-libstdc++ -static-libgcc)
if(P2A_WITH_CUDA)
  target_compile_definitions(p2a-fusion-bench PRIVATE P2A_WITH_CUDA)
  target_link_libraries(p2a-fusion-bench PRIVATE CUDA::cudart_static)
endif()

if(NOT P2A_KERNELS_ONLY)
  # The RGB-D field above the kernels: surface extraction into the common point cloud type.
  add_library(p2a_field_rgbd rgbd_field.cc surface_extraction.cc)
  target_link_libraries(p2a_field_rgbd PUBLIC p2a_tsdf p2a_field p2a_common)
  p2a_test(field_rgbd_test SOURCES surface_extraction_test.cc
           LIBS p2a_field_rgbd p2a_test_support opencv_core)
endif()
