# Shared helpers for vfix's module CMake files.

# Warnings for our own code only (imported targets' headers are SYSTEM includes).
function(vfix_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local)
endfunction()

# vfix_test(NAME SOURCES... LIBS ...): one GoogleTest executable registered with CTest.
function(vfix_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;PROPERTIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  vfix_warnings(${name})
  include(GoogleTest)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ${ARG_PROPERTIES})
endfunction()

# vfix_benchmark(NAME SOURCES... LIBS ...): a Google Benchmark executable (not a CTest test).
function(vfix_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  vfix_warnings(${name})
endfunction()
