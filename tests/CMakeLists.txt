# End-to-end tests: the vfix program run as a user runs it.
vfix_test(test_cli
  SOURCES test_cli_force.cpp test_cli_perception.cpp test_cli_detect.cpp test_cli_teleop.cpp
  LIBS vfix::constraints vfix::perception vfix_test_support octomap nlohmann_json::nlohmann_json)
target_include_directories(test_cli SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_cli PRIVATE VFIX_BINARY="$<TARGET_FILE:vfix>"
                                            VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
                                            VFIX_OPENCV_DATA="${VFIX_OPENCV_DATA}")
add_dependencies(test_cli vfix)
