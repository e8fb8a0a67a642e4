# Numerics shared by CPU and CUDA. Depends on nothing but the standard library (and CUDA when on),
# so that this target and its tests build and run on the device machine.
add_library(p2a_kernels depth_unprojection_cpu.cc)
target_include_directories(p2a_kernels PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(p2a_kernels PUBLIC Threads::Threads)
if(P2A_WITH_CUDA)
  target_sources(p2a_kernels PRIVATE depth_unprojection.cu)
  target_compile_definitions(p2a_kernels PRIVATE P2A_WITH_CUDA)
  target_link_libraries(p2a_kernels PUBLIC CUDA::cudart_static)
endif()

if(NOT P2A_FUZZ)
  p2a_test(kernels_test SOURCES depth_unprojection_test.cc parallel_for_test.cc LIBS p2a_kernels)
  if(P2A_WITH_CUDA)
    target_sources(kernels_test PRIVATE cuda_status_test.cc)
  endif()
  # Static C++ runtime: the test binary built here is carried to and run on the device machine.
  target_link_options(kernels_test PRIVATE -static-libstdc++ -static-libgcc)
endif()
