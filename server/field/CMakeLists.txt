# Field-agnostic answers (best point, modes, agreement) and the single-view baseline.
add_library(p2a_field answer.cc single_view.cc)
target_link_libraries(p2a_field PUBLIC p2a_common opencv_core)
p2a_test(field_answer_test SOURCES answer_test.cc answer_test_util.cc LIBS p2a_field)
