# vfix::teleop: the bilateral loop at 1 kHz: the real-time loop clock, the transparency layer
# (mapping, clutch, position-force), the energy-tank passivity layer, the master-slave channel,
# the session (safety rules, guidance), the log ring and the session summary. Links the device
# interfaces (vfix::devices), the hand-off primitives and constraints; never OpenCV, PCL, MuJoCo
# or a driver.
add_library(vfix_teleop src/bilateral_channel.cpp src/energy_tank.cpp src/log_figures.cpp src/log_record.cpp src/log_ring.cpp src/mapping.cpp src/realtime_loop.cpp src/session.cpp src/session_summary.cpp
  src/transparency.cpp)
add_library(vfix::teleop ALIAS vfix_teleop)
target_include_directories(vfix_teleop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_teleop PUBLIC Eigen3::Eigen vfix::constraints vfix::devices vfix::core nlohmann_json::nlohmann_json PRIVATE Threads::Threads)
vfix_warnings(vfix_teleop)

vfix_test(test_teleop
  SOURCES test/test_bilateral_channel.cpp test/test_energy_tank.cpp test/test_mapping.cpp test/test_realtime_loop.cpp test/test_session.cpp
  LIBS vfix::teleop vfix::sim_devices Threads::Threads
  LABELS unit)

# The CSV logger alone (std and Eigen only), so the ThreadSanitizer tree (scripts/test.sh) builds just this.
vfix_test(test_log_ring
  SOURCES test/test_log_ring.cpp src/log_ring.cpp src/log_record.cpp
  LIBS vfix::core Eigen3::Eigen Threads::Threads
  LABELS unit)
target_include_directories(test_log_ring PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# A tool that prints the loop's figures (a real-time run, not a Google Benchmark).
add_executable(vfix_bench_loop bench/bench_loop.cpp)
target_link_libraries(vfix_bench_loop PRIVATE vfix::teleop vfix::constraints vfix::sim_devices)
vfix_warnings(vfix_bench_loop)

