# The simulation that stands in for every device, in two libraries:
#  - vfix::sim_devices: a simulated Omega 7 held by a simulated hand (SimHapticMaster) and a
#    kinematic slave arm; Eigen only, for the loop's tests and benchmark.
#  - vfix::sim: the MuJoCo table scene (random bolts, the fixture, distractors) and the
#    teleoperation world (arm under impedance, gripper, wrist sensor), the eye-in-hand stereo
#    camera rendered offscreen through OSMesa, and the simulated experiment of `vfix teleop --sim`
#    (operators, the perception thread on rendered frames, logs, summary, plots).
add_library(vfix_sim_devices src/haptic_master.cpp)
add_library(vfix::sim_devices ALIAS vfix_sim_devices)
target_include_directories(vfix_sim_devices PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_sim_devices PUBLIC vfix::devices Eigen3::Eigen)
vfix_warnings(vfix_sim_devices)

add_library(vfix_sim
  src/scene.cpp
  src/world.cpp
  src/stereo_camera.cpp
  src/povray_camera.cpp
  src/experiment.cpp
  src/operator.cpp
  src/operator_eyes.cpp
  src/human_operator.cpp
  src/paired_comparison.cpp
  src/perception_worker.cpp
  src/ros_trial.cpp
  src/camera_imperfections.cpp
  src/plots.cpp
  src/session_view.cpp)
add_library(vfix::sim ALIAS vfix_sim)
target_link_libraries(vfix_sim
  PUBLIC vfix::sim_devices vfix::teleop vfix::perception vfix::constraints vfix::core Eigen3::Eigen opencv_core
  PRIVATE vfix::pipeline mujoco::mujoco PkgConfig::OSMesa nlohmann_json::nlohmann_json opencv_imgproc opencv_imgcodecs opencv_videoio opencv_highgui Threads::Threads)
if(VFIX_HAVE_ROS)  # vfix teleop --sim --ros
  target_link_libraries(vfix_sim PRIVATE vfix::ros_bridge)
  target_compile_definitions(vfix_sim PRIVATE VFIX_HAVE_ROS=1)
else()
  target_compile_definitions(vfix_sim PRIVATE VFIX_HAVE_ROS=0)
endif()
vfix_warnings(vfix_sim)

vfix_test(test_sim_devices SOURCES test/test_haptic_master.cpp LIBS vfix::sim_devices LABELS unit)
vfix_test(test_sim
  SOURCES test/test_stereo_camera.cpp test/test_world.cpp test/test_human_operator.cpp test/test_human_operator_task.cpp
          test/test_camera_imperfections.cpp test/test_experiment.cpp
  LIBS vfix::sim vfix::perception opencv_imgproc opencv_calib3d
  LABELS unit)
