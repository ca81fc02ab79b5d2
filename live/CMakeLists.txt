# vfix::live: the live session on devices (vfix teleop --config live.yaml, vfix devices): each
# device real, or its protocol peer spoken to through the real driver (the dry run).
add_library(vfix_live src/live_config.cpp src/live_session.cpp)
add_library(vfix::live ALIAS vfix_live)
target_include_directories(vfix_live PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_live
  PUBLIC vfix::teleop Eigen3::Eigen
  PUBLIC vfix::drivers vfix::cameras
  PRIVATE vfix::pipeline vfix::perception vfix::constraints vfix::core yaml-cpp nlohmann_json::nlohmann_json Threads::Threads)
vfix_warnings(vfix_live)
