# vfix::teleop: the bilateral loop. Today: the real-time loop clock, the energy-tank passivity
# layer, the master-slave channel, mapping, transparency layer and session. Links only the device
# interfaces (vfix::drivers), never the simulator or perception.
add_library(vfix_teleop src/bilateral_channel.cpp src/energy_tank.cpp src/log_figures.cpp src/log_ring.cpp src/mapping.cpp src/realtime_loop.cpp src/session.cpp
  src/transparency.cpp)
add_library(vfix::teleop ALIAS vfix_teleop)
target_include_directories(vfix_teleop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_teleop PUBLIC Eigen3::Eigen vfix::constraints vfix::drivers PRIVATE Threads::Threads)
vfix_warnings(vfix_teleop)

vfix_test(test_teleop
  SOURCES test/test_bilateral_channel.cpp test/test_energy_tank.cpp test/test_mapping.cpp test/test_realtime_loop.cpp test/test_session.cpp
  LIBS vfix::teleop vfix::drivers_sim Threads::Threads)

# The log ring alone (std only), so the ThreadSanitizer tree (scripts/test.sh) builds just this.
vfix_test(test_log_ring
  SOURCES test/test_log_ring.cpp src/log_ring.cpp
  LIBS Threads::Threads)
target_include_directories(test_log_ring PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# A tool that prints the loop's figures (a real-time run, not a Google Benchmark).
add_executable(vfix_bench_loop bench/bench_loop.cpp)
target_link_libraries(vfix_bench_loop PRIVATE vfix::teleop vfix::constraints vfix::drivers_sim)
vfix_warnings(vfix_bench_loop)

# vfix::teleop_vision: from stereo pairs to published fixtures on the perception thread (detector,
# tracker, FixtureSet), shared by the simulated and the live session.
add_library(vfix_teleop_vision src/fixture_pipeline.cpp)
add_library(vfix::teleop_vision ALIAS vfix_teleop_vision)
target_include_directories(vfix_teleop_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_teleop_vision PUBLIC vfix::perception vfix::constraints opencv_core PRIVATE octomap)
target_include_directories(vfix_teleop_vision SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
vfix_warnings(vfix_teleop_vision)
vfix_test(test_fixture_pipeline SOURCES test/test_fixture_pipeline.cpp LIBS vfix::teleop_vision octomap opencv_imgcodecs)
target_include_directories(test_fixture_pipeline SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_fixture_pipeline PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# vfix::teleop_sim: the simulated experiment around the loop (world, operators, the perception
# thread on rendered images, logs, summary, plots). A library of its own so that the loop's
# library stays free of perception and PCL.
add_library(vfix_teleop_sim src/sim/experiment.cpp src/sim/operator.cpp src/sim/perception_worker.cpp src/sim/plots.cpp)
add_library(vfix::teleop_sim ALIAS vfix_teleop_sim)
target_link_libraries(vfix_teleop_sim
  PUBLIC vfix::teleop vfix::drivers_sim
  PRIVATE vfix::teleop_vision vfix::perception vfix::constraints nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs Threads::Threads)
vfix_warnings(vfix_teleop_sim)

# vfix::teleop_live: the live session on devices (vfix teleop --config live.yaml, vfix devices): each
# device real, or a simulated peer spoken to through the real driver and protocol.
add_library(vfix_teleop_live src/live/live_config.cpp src/live/live_session.cpp)
add_library(vfix::teleop_live ALIAS vfix_teleop_live)
target_link_libraries(vfix_teleop_live
  PUBLIC vfix::teleop Eigen3::Eigen
  PRIVATE vfix::teleop_vision vfix::drivers vfix::cameras vfix::perception vfix::constraints yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
vfix_warnings(vfix_teleop_live)
