# The vfix command line: thin front ends over the libraries.
add_executable(vfix vfix_main.cpp force_command.cpp eval_stereo_command.cpp calibrate_command.cpp
  render_dataset_command.cpp detect_command.cpp export_models_command.cpp teleop_command.cpp teleop_curve.cpp teleop_sweep.cpp devices_command.cpp
  peer_command.cpp perception_node_command.cpp)
target_link_libraries(vfix PRIVATE vfix::sim vfix::live vfix::drivers vfix::pipeline vfix::constraints vfix::perception opencv_imgcodecs opencv_imgproc octomap CLI11::CLI11)
target_include_directories(vfix SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(vfix PRIVATE VFIX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(VFIX_HAVE_ROS)
  target_link_libraries(vfix PRIVATE vfix::ros_bridge)
  target_compile_definitions(vfix PRIVATE VFIX_HAVE_ROS=1)
else()
  target_compile_definitions(vfix PRIVATE VFIX_HAVE_ROS=0)
endif()
vfix_warnings(vfix)
