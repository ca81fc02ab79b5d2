# vfix::drivers: devices, real and simulated. Today: the simulated stereo camera (MuJoCo,
# rendered offscreen through Mesa's OSMesa), the table scene it renders, and the simulated
# haptic master held by a simulated operator.
add_library(vfix_drivers
  src/sim_haptic_master.cpp
  src/sim_scene.cpp
  src/sim_stereo_camera.cpp
  src/sim_world.cpp)
add_library(vfix::drivers ALIAS vfix_drivers)
target_include_directories(vfix_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_drivers
  PUBLIC vfix::perception Eigen3::Eigen opencv_core
  PRIVATE vfix::constraints mujoco::mujoco PkgConfig::OSMesa opencv_imgproc opencv_imgcodecs)
vfix_warnings(vfix_drivers)

vfix_test(test_drivers
  SOURCES test/test_sim_camera.cpp test/test_sim_haptic_master.cpp test/test_sim_world.cpp
  LIBS vfix::drivers vfix::perception opencv_imgproc opencv_calib3d)
