cmake_minimum_required(VERSION 3.25)
# C is enabled because PCL's CMake config pulls VTK, which needs MPI's C bindings.
project(point2act VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND P2A_FUZZ)
  set(CMAKE_BUILD_TYPE Debug CACHE STRING "Build type" FORCE)  # assertions on (see P2A_FUZZ)
elseif(NOT CMAKE_BUILD_TYPE)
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
# Only the libFuzzer targets of fuzz/ and the libraries they need, instrumented with ASan and
# UBSan; for a separate build directory configured with clang (docs/FUZZING.md).
option(P2A_FUZZ "Build only the libFuzzer targets (clang)" OFF)
# The simulated camera and arm of p2a-agent (--camera sim, --arm sim) and the oracle backend of
# p2a-proxy. OFF: those two binaries are built without them and, like p2a-server, link no p2a_sim
# (tests still build on p2a_sim).
option(P2A_SIM_BACKENDS "Build the simulated backends into p2a-agent and p2a-proxy" ON)
if(P2A_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "P2A_FUZZ needs clang: configure with CC=clang CXX=clang++")
  endif()
  if(P2A_KERNELS_ONLY)
    message(FATAL_ERROR "P2A_FUZZ and P2A_KERNELS_ONLY exclude each other")
  endif()
  # No CUDA: the fuzzed parsers are host code, and nvcc would not take the sanitizer flags.
  set(P2A_WITH_CUDA OFF CACHE BOOL "Build the CUDA backends" FORCE)
  # Every object instrumented (coverage for the fuzzer, ASan, UBSan); -O1 over the Debug build
  # type, which keeps assertions on.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -O1 -gline-tables-only)
  add_link_options(-fsanitize=address,undefined)
endif()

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
  # What every library above the kernels links; the fuzz build links nothing heavier.
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(absl REQUIRED)
  find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
  find_package(spdlog REQUIRED)
  find_package(nlohmann_json 3 REQUIRED)
  find_package(Protobuf REQUIRED)
  find_package(gRPC CONFIG REQUIRED)  # also p2a_net's token tables, read by both configs
  find_package(OpenSSL REQUIRED)
  find_package(CURL REQUIRED)
endif()

if(P2A_FUZZ)
  # No PCL, VTK, MuJoCo or httplib: only the fuzzed libraries and their own.
  add_subdirectory(common/kernels)
  add_subdirectory(common)
  add_subdirectory(proto)
  add_subdirectory(sim)
  add_subdirectory(pointing_proxy)
  add_subdirectory(server)
  add_subdirectory(fuzz)
  return()
endif()

if(NOT P2A_KERNELS_ONLY)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(httplib REQUIRED IMPORTED_TARGET cpp-httplib)
  # PCL's config pulls VTK, which needs MPI's C bindings found first.
  find_package(MPI COMPONENTS C)
  find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search features filters)
endif()

# Components, lowest first. The kernels (CUDA + standard library) build in every configuration.
add_subdirectory(common/kernels)
add_subdirectory(server/field/tsdf)
add_subdirectory(server/field/nerf)
if(NOT P2A_KERNELS_ONLY)
  add_subdirectory(common)
  add_subdirectory(server/field)
  add_subdirectory(server/grasp)
  add_subdirectory(proto)
  add_subdirectory(sim)
  add_subdirectory(pointing_proxy)
  add_subdirectory(server)
  add_subdirectory(robot_agent)
  add_subdirectory(bench)
  add_subdirectory(client)
  add_subdirectory(tests)
endif()
