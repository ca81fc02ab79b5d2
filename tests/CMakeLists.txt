# End-to-end tests: the vfix program run as a user runs it.
vfix_test(test_cli
  SOURCES test_cli_force.cpp test_cli_perception.cpp test_cli_detect.cpp test_cli_teleop.cpp test_cli_bad_input.cpp
  LIBS vfix::constraints vfix::perception vfix_test_support octomap nlohmann_json::nlohmann_json opencv_imgcodecs opencv_imgproc
       opencv_videoio
  LABELS e2e)
target_include_directories(test_cli SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_cli PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                            VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                            VFIX_OPENCV_DATA="${VFIX_OPENCV_DATA}"
                                            VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>")
add_dependencies(test_cli vfix fake_dhd)

# The live session against every protocol peer at once (the hardware-in-the-loop dry run). It serves
# a GigE Vision fake camera on the loopback interface, one at a time with the camera tests. Its
# 1 kHz loop and the peers' threads are judged in real time (stale cycles, poll rates): it runs
# alone, not beside a test that takes both cores.
vfix_test(test_cli_live
  SOURCES test_cli_live.cpp
  LIBS vfix_test_support nlohmann_json::nlohmann_json
  PROPERTIES RESOURCE_LOCK gige_loopback RUN_SERIAL TRUE
  LABELS e2e)
target_compile_definitions(test_cli_live PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                                 VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                 VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>")
add_dependencies(test_cli_live vfix fake_dhd)

# Faults injected into the dry run: every peer a process of its own (vfix peer), stopped, garbled
# or closed from outside while the session runs; timed in real time, so alone as the dry run.
vfix_test(test_live_faults
  SOURCES test_live_faults.cpp
  LIBS vfix_test_support nlohmann_json::nlohmann_json
  PROPERTIES RESOURCE_LOCK gige_loopback RUN_SERIAL TRUE
  LABELS e2e)
target_compile_definitions(test_live_faults PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                                    VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                    VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>")
add_dependencies(test_live_faults vfix fake_dhd)

# The long run in real time (2 minutes here; ./scripts/soak.sh MINUTES for longer).
vfix_test(test_live_soak
  SOURCES test_live_soak.cpp
  LIBS vfix_test_support nlohmann_json::nlohmann_json
  PROPERTIES RESOURCE_LOCK gige_loopback TIMEOUT 600
  LABELS e2e)
target_compile_definitions(test_live_soak PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>" VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_dependencies(test_live_soak vfix fake_dhd)

# ROS 1 bags as datasets (built with VFIX_ROS).
if(VFIX_HAVE_ROS)
  vfix_test(test_cli_bag
    SOURCES test_cli_bag.cpp
    LIBS vfix_test_support opencv_imgcodecs
    LABELS e2e)
  target_compile_definitions(test_cli_bag PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                                  VFIX_TEST_SUPPORT_DIR="${CMAKE_CURRENT_SOURCE_DIR}/support")
  add_dependencies(test_cli_bag vfix)
endif()
if(VFIX_HAVE_ROS)
  # roscore, rosbag play and rostopic beside vfix perception-node (a master of the test's own on a
  # free loopback port).
  vfix_test(test_ros_nodes
    SOURCES test_ros_nodes.cpp
    LIBS vfix_test_support vfix::ros_bridge vfix::ros1 vfix::msgs vfix::perception nlohmann_json::nlohmann_json
         opencv_imgcodecs
    PROPERTIES RESOURCE_LOCK gige_loopback
    LABELS e2e)
  target_compile_definitions(test_ros_nodes PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                                    VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                                    VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>"
                                                    VFIX_MSGS_PYTHON="${PROJECT_BINARY_DIR}/ros/gen/python")
  target_include_directories(test_ros_nodes PRIVATE ${PROJECT_SOURCE_DIR}/ros/src)  # the camera's message conversions
  add_dependencies(test_ros_nodes vfix fake_dhd vfix_msgs_generate)
endif()
