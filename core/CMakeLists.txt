# vfix::core: the thread hand-off primitives, header-only and std-only: SnapshotChannel (immutable
# snapshots from slow threads to the loop), LatestValue (a wait-free triple-buffered mailbox),
# PublishedFigures (counters for slow readers), SpscRing (the log ring), LogHistogram (percentiles of
# a run of any length). Every module that hands data between threads uses these and nothing
# hand-written.
add_library(vfix_core INTERFACE)
add_library(vfix::core ALIAS vfix_core)
target_include_directories(vfix_core INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_core INTERFACE Threads::Threads)

# Also built in the ThreadSanitizer tree (scripts/test.sh).
vfix_test(test_core
  SOURCES test/test_snapshot_channel.cpp test/test_latest_value.cpp test/test_spsc_ring.cpp test/test_log_histogram.cpp
  LIBS vfix::core
  LABELS unit)
