# Project-wide CMake helpers.

# Where tests find the real captures of ../shared/data; $P2A_DATA_DIR overrides it at run time.
set(P2A_DEFAULT_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the real posed captures used by tests")

# p2a_test(NAME SOURCES a.cc b.cc LIBS lib1 lib2): a GoogleTest executable registered with ctest.
function(p2a_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE P2A_DEFAULT_DATA_DIR="${P2A_DEFAULT_DATA_DIR}")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
                       PROPERTIES ENVIRONMENT "P2A_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
