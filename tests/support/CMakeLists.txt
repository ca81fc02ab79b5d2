# Helpers shared by tests and benchmarks (not part of the product).
add_library(vfix_test_support STATIC test_files.cpp)
target_include_directories(vfix_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vfix_test_support PUBLIC vfix::constraints)
vfix_warnings(vfix_test_support)
