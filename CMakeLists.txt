cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's CMake config pulls VTK, which needs MPI's C bindings.
project(point2act VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# CUDA is optional: on when nvcc is found, off for a CPU-only build.
include(CheckLanguage)
check_language(CUDA)
if(CMAKE_CUDA_COMPILER)
  set(p2a_cuda_default ON)
else()
  set(p2a_cuda_default OFF)
endif()
option(P2A_WITH_CUDA "Build the CUDA backends" ${p2a_cuda_default})
# Only the portable kernels and their tests: CUDA, Eigen and the standard library, for the
# device machine that has none of the Debian -dev libraries.
option(P2A_KERNELS_ONLY "Build only the CUDA/CPU kernel libraries and their tests" OFF)

if(P2A_WITH_CUDA)
  if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
    set(CMAKE_CUDA_ARCHITECTURES 80 86 89 90)
  endif()
  enable_language(CUDA)
  set(CMAKE_CUDA_STANDARD 17)
  set(CMAKE_CUDA_STANDARD_REQUIRED ON)
  # Static runtime so that a build made here runs on the device machine as it is.
  set(CMAKE_CUDA_RUNTIME_LIBRARY Static)
  find_package(CUDAToolkit REQUIRED)
endif()

find_package(GTest REQUIRED)
include(GoogleTest)
enable_testing()
include(cmake/p2a.cmake)

if(NOT P2A_KERNELS_ONLY)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(absl REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(spdlog REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Protobuf REQUIRED)
  # PCL's config pulls VTK, which needs MPI's C bindings found first.
  find_package(MPI COMPONENTS C)
  find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search features filters)
endif()

# Components, lowest first. The kernels (CUDA + standard library) build in every configuration.
add_subdirectory(common/kernels)
add_subdirectory(server/field/tsdf)
if(NOT P2A_KERNELS_ONLY)
  add_subdirectory(common)
  add_subdirectory(server/field)
  add_subdirectory(server/grasp)
  add_subdirectory(proto)
  add_subdirectory(sim)
  add_subdirectory(bench)
  add_subdirectory(client)
  add_subdirectory(tests)
endif()
