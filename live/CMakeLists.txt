# vfix::live: the live session on devices (vfix teleop --config live.yaml, vfix devices): each
# device real, or its protocol peer spoken to through the real driver (the dry run).
add_library(vfix_live src/live_config.cpp src/live_session.cpp)
add_library(vfix::live ALIAS vfix_live)
target_include_directories(vfix_live PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_live
  PUBLIC vfix::teleop Eigen3::Eigen
  PUBLIC vfix::drivers vfix::cameras
  PRIVATE vfix::pipeline vfix::perception vfix::constraints vfix::core yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
if(VFIX_HAVE_ROS)  # perception: {source: ros}
  target_link_libraries(vfix_live PRIVATE vfix::ros_bridge)
  target_compile_definitions(vfix_live PRIVATE VFIX_HAVE_ROS=1)
else()
  target_compile_definitions(vfix_live PRIVATE VFIX_HAVE_ROS=0)
endif()
vfix_warnings(vfix_live)
