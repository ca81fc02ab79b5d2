cmake_minimum_required(VERSION 3.22)
# C as well as CXX: find_package(PCL) needs VTK's MPI::MPI_C (measured on Debian 12).
project(vfix VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# -O2, never -march=native: Eigen's alignment assumptions break when our flags differ from PCL's.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(VFIX_FUZZ "Build the libFuzzer targets (fuzz/; clang only, see scripts/fuzz.sh)" OFF)
if(VFIX_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -g -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

set(VFIX_SANITIZE "" CACHE STRING "Sanitizers for a dedicated build tree: thread, or address,undefined, or empty")
if(VFIX_SANITIZE)
  # Any finding fails the test: no recovery from undefined behaviour either.
  add_compile_options(-fsanitize=${VFIX_SANITIZE} -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${VFIX_SANITIZE} -fno-sanitize-recover=all)
endif()

include(cmake/vfix.cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(assimp REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Threads REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio highgui)
find_package(mujoco REQUIRED)
# Only the components perception links; PCL_LIBRARIES would drag in VTK, Qt and OpenNI.
find_package(PCL 1.13 REQUIRED COMPONENTS common filters search kdtree sample_consensus segmentation io features registration)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMesa REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(Modbus REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(Aravis REQUIRED IMPORTED_TARGET aravis-0.8)

# ROS 1 (Debian's roscpp 1.15 packages): AUTO builds the ROS parts where the packages are present.
set(VFIX_ROS AUTO CACHE STRING "ROS 1 support (rosbag datasets): AUTO, ON or OFF")
set_property(CACHE VFIX_ROS PROPERTY STRINGS AUTO ON OFF)
set(VFIX_HAVE_ROS OFF)
if(NOT VFIX_ROS STREQUAL "OFF")
  # Debian's ROS Python modules (genmsg, gencpp; ament_package, which rosbag_storage's CMake files
  # run through pluginlib's) are installed for Debian's python3, not for another one first on PATH.
  if(EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Debian's python3, for which ROS's Python modules are installed")
  endif()
  find_package(Python3 COMPONENTS Interpreter)
  pkg_check_modules(ROS1 IMPORTED_TARGET roscpp roscpp_serialization rostime tf2 tf2_ros message_filters)
  # rosbag_storage's pkg-config file names a pluginlib.pc that Debian does not ship: its CMake
  # configuration finds the ROS 2 pluginlib and class_loader Debian builds it with.
  find_package(rosbag_storage QUIET)
  # cv_bridge's pkg-config file would link every OpenCV contrib module: take its library alone.
  find_library(CV_BRIDGE_LIBRARY cv_bridge)
  find_path(SENSOR_MSGS_INCLUDE_DIR sensor_msgs/Image.h)
  # gencpp generates vfix_msgs' C++ headers from the .msg files, as catkin would.
  find_program(GENCPP_SCRIPT gen_cpp.py PATHS /usr/lib/gencpp NO_DEFAULT_PATH)
  find_program(GENPY_SCRIPT genmsg_py.py PATHS /usr/lib/genpy NO_DEFAULT_PATH)
  find_path(STD_MSGS_MSG_DIR Header.msg PATHS /usr/share/std_msgs/msg NO_DEFAULT_PATH)
  find_path(GEOMETRY_MSGS_MSG_DIR Pose.msg PATHS /usr/share/geometry_msgs/msg NO_DEFAULT_PATH)
  if(ROS1_FOUND AND rosbag_storage_FOUND AND CV_BRIDGE_LIBRARY AND SENSOR_MSGS_INCLUDE_DIR AND GENCPP_SCRIPT AND GENPY_SCRIPT AND
     STD_MSGS_MSG_DIR AND GEOMETRY_MSGS_MSG_DIR AND Python3_Interpreter_FOUND)
    set(VFIX_HAVE_ROS ON)
    add_library(vfix_ros1 INTERFACE)
    add_library(vfix::ros1 ALIAS vfix_ros1)
    target_link_libraries(vfix_ros1 INTERFACE PkgConfig::ROS1 ${rosbag_storage_LIBRARIES} ${CV_BRIDGE_LIBRARY})
    target_include_directories(vfix_ros1 SYSTEM INTERFACE ${SENSOR_MSGS_INCLUDE_DIR} ${rosbag_storage_INCLUDE_DIRS})
  elseif(VFIX_ROS STREQUAL "ON")
    message(FATAL_ERROR "VFIX_ROS=ON but ROS 1 was not found (rosbag_storage, roscpp, tf2_ros, message_filters, cv_bridge, "
                        "sensor_msgs, gencpp); "
                        "run scripts/install-deps.sh")
  else()
    message(STATUS "ROS 1 not found: vfix is built without its ROS parts (scripts/install-deps.sh installs them)")
  endif()
endif()
set(VFIX_BUILT_WITH_ROS ${VFIX_HAVE_ROS} CACHE INTERNAL "Whether the ROS parts are built (scripts/test.sh reads it)")

set(VFIX_OPENCV_DATA "/usr/share/doc/opencv-doc/examples/data" CACHE PATH
    "opencv-doc's example data (Aloe stereo pair, chessboard pairs) used by the accuracy tests")

enable_testing()

# In dependency order; each module's CMakeLists.txt says what it holds and what it may use.
add_subdirectory(core)
add_subdirectory(devices)
add_subdirectory(constraints)
add_subdirectory(tests/support)
add_subdirectory(perception)
add_subdirectory(pipeline)
add_subdirectory(drivers)
add_subdirectory(teleop)
add_subdirectory(sim)
if(VFIX_HAVE_ROS)
  add_subdirectory(ros)
endif()
add_subdirectory(live)
add_subdirectory(tools)
if(VFIX_FUZZ)
  add_subdirectory(fuzz)
endif()
add_subdirectory(tests)
