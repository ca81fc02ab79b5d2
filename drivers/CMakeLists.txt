# Two libraries, so that the 1 kHz loop links no simulator and no perception:
#  - vfix::drivers: the device interfaces the loop sees, the real devices (the KUKA LWR4+ over
#    FRI 1.0, the Omega 7 through Force Dimension's SDK loaded at run time, the ATI Net F/T over
#    RDT, the Robotiq 2F-85 over Modbus) and the protocol peers that stand in for them. Eigen,
#    threads, dlopen and libmodbus only.
#  - vfix::drivers_sim: the simulated world (MuJoCo, rendered offscreen through Mesa's OSMesa),
#    its stereo camera and the simulated haptic master.
add_library(vfix_drivers
  src/force_dimension.cpp
  src/fri/fri_arm.cpp
  src/fri/sim_krc.cpp
  src/net/udp_socket.cpp
  src/netft.cpp
  src/robotiq.cpp)
add_library(vfix::drivers ALIAS vfix_drivers)
target_include_directories(vfix_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vfix_drivers PUBLIC Eigen3::Eigen PRIVATE PkgConfig::Modbus Threads::Threads ${CMAKE_DL_LIBS})
vfix_warnings(vfix_drivers)

add_library(vfix_drivers_sim
  src/sim_haptic_master.cpp
  src/sim_scene.cpp
  src/sim_stereo_camera.cpp
  src/sim_world.cpp)
add_library(vfix::drivers_sim ALIAS vfix_drivers_sim)
target_link_libraries(vfix_drivers_sim
  PUBLIC vfix::drivers vfix::perception Eigen3::Eigen opencv_core
  PRIVATE vfix::constraints mujoco::mujoco PkgConfig::OSMesa opencv_imgproc opencv_imgcodecs)
vfix_warnings(vfix_drivers_sim)

# Stereo image sources for the perception thread: Aravis GigE Vision cameras, OpenCV
# VideoCapture devices, the dataset player.
add_library(vfix_cameras src/aravis_stereo.cpp src/stereo_source.cpp)
add_library(vfix::cameras ALIAS vfix_cameras)
target_include_directories(vfix_cameras PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vfix_cameras
  PUBLIC opencv_core
  PRIVATE vfix::drivers vfix::perception PkgConfig::Aravis opencv_imgproc opencv_imgcodecs opencv_videoio)
vfix_warnings(vfix_cameras)

# One GigE Vision fake per address (GVCP port 3956): these tests never run two at once.
vfix_test(test_cameras SOURCES test/test_stereo_source.cpp LIBS vfix::cameras PROPERTIES RESOURCE_LOCK gige_loopback)
target_compile_definitions(test_cameras PRIVATE VFIX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

vfix_test(test_drivers_sim
  SOURCES test/test_sim_camera.cpp test/test_sim_haptic_master.cpp test/test_sim_world.cpp
  LIBS vfix::drivers_sim vfix::perception opencv_imgproc opencv_calib3d)

# The real devices against their protocol peers (also built in the ThreadSanitizer tree).
vfix_test(test_devices
  SOURCES test/test_force_dimension.cpp test/test_fri.cpp test/test_netft.cpp test/test_robotiq.cpp
  LIBS vfix::drivers ${CMAKE_DL_LIBS})
# A stand-in for Force Dimension's SDK (libdhd.so), for the Omega 7 driver's tests.
add_library(fake_dhd SHARED test/fake_dhd.cpp)
set_target_properties(fake_dhd PROPERTIES OUTPUT_NAME dhd LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/fake_dhd)
target_compile_definitions(test_devices PRIVATE VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>")
add_dependencies(test_devices fake_dhd)
