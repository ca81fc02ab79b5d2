# The real devices, each protocol peer (the simulated device at the far end of the wire) in a file
# of its own beside its driver:
#  - vfix::drivers: the KUKA LWR4+ over FRI 1.0 (fri/: packets, FriArm; SimKrc), the Omega 7
#    through Force Dimension's SDK loaded at run time (force_dimension; its fake SDK is a test
#    library), the ATI Net F/T over RDT (netft; SimNetFt), the Robotiq 2F-85 over Modbus (robotiq;
#    SimRobotiq). Eigen, threads, dlopen and libmodbus only: the live loop links this.
#  - vfix::cameras: stereo image sources: two Aravis GigE Vision cameras (aravis_stereo;
#    FakeGigECamera), two OpenCV VideoCapture devices.
# The UDP socket, monotonic clock and real-time priority helpers both libraries use (private).
add_library(vfix_drivers_net STATIC src/net/udp_socket.cpp)
target_include_directories(vfix_drivers_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
vfix_warnings(vfix_drivers_net)

add_library(vfix_drivers
  src/force_dimension.cpp
  src/peer_fault.cpp
  src/fri/fri_arm.cpp
  src/fri/sim_krc.cpp
  src/netft.cpp
  src/sim_netft.cpp
  src/robotiq.cpp
  src/sim_robotiq.cpp)
add_library(vfix::drivers ALIAS vfix_drivers)
target_include_directories(vfix_drivers PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vfix_drivers PUBLIC Eigen3::Eigen vfix::devices vfix::core PRIVATE vfix_drivers_net PkgConfig::Modbus Threads::Threads ${CMAKE_DL_LIBS})
vfix_warnings(vfix_drivers)

add_library(vfix_cameras src/aravis_stereo.cpp src/fake_gige_camera.cpp src/video_capture_stereo.cpp)
add_library(vfix::cameras ALIAS vfix_cameras)
target_include_directories(vfix_cameras PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vfix_cameras
  PUBLIC vfix::stereo_source
  PRIVATE vfix_drivers_net PkgConfig::Aravis opencv_imgproc opencv_videoio)
vfix_warnings(vfix_cameras)

# One GigE Vision fake per address (GVCP port 3956): these tests never run two at once.
vfix_test(test_cameras SOURCES test/test_cameras.cpp LIBS vfix::cameras PROPERTIES RESOURCE_LOCK gige_loopback LABELS unit)
target_compile_definitions(test_cameras PRIVATE VFIX_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The real devices against their protocol peers (also built in the ThreadSanitizer tree).
vfix_test(test_devices
  SOURCES test/test_force_dimension.cpp test/test_fri.cpp test/test_netft.cpp test/test_robotiq.cpp
  LIBS vfix::drivers ${CMAKE_DL_LIBS}
  LABELS unit)
# A stand-in for Force Dimension's SDK (libdhd.so), for the Omega 7 driver's tests.
add_library(fake_dhd SHARED test/fake_dhd.cpp)
set_target_properties(fake_dhd PROPERTIES OUTPUT_NAME dhd LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/fake_dhd)
target_compile_definitions(test_devices PRIVATE VFIX_FAKE_DHD="$<TARGET_FILE:fake_dhd>")
add_dependencies(test_devices fake_dhd)
