# Shared helpers for vfix's module CMake files.

option(VFIX_WERROR "Warnings are errors in vfix's own code (GCC)" ON)

# Warnings for our own code only (imported targets' headers are SYSTEM includes).
function(vfix_warnings target)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow=local)
    if(VFIX_WERROR)
      target_compile_options(${target} PRIVATE -Werror)
    endif()
  else()
    target_compile_options(${target} PRIVATE -Wall -Wextra)
  endif()
endfunction()

# vfix_test(NAME SOURCES... LIBS ... LABELS unit|e2e [PROPERTIES ...]): one GoogleTest executable
# registered with CTest. `unit`: fast, in-process (also run under AddressSanitizer +
# UndefinedBehaviorSanitizer); `e2e`: runs the vfix program or whole sessions.
function(vfix_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;PROPERTIES;LABELS" ${ARGN})
  if(NOT ARG_LABELS)
    message(FATAL_ERROR "vfix_test(${name}): give LABELS unit or e2e")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  vfix_warnings(${name})
  include(GoogleTest)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 LABELS "${ARG_LABELS}" ${ARG_PROPERTIES})
endfunction()

# vfix_benchmark(NAME SOURCES... LIBS ...): a Google Benchmark executable (not a CTest test).
function(vfix_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} benchmark::benchmark)
  vfix_warnings(${name})
endfunction()
