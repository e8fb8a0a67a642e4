# Project-wide tests that are not unit tests of one component.
add_test(NAME clang_format COMMAND ${PROJECT_SOURCE_DIR}/scripts/check-format)
