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
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(mujoco REQUIRED)
# Only the components perception links; PCL_LIBRARIES would drag in VTK, Qt and OpenNI.
find_package(PCL 1.13 REQUIRED COMPONENTS common filters search kdtree sample_consensus segmentation io features registration)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMesa REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(Modbus REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(Aravis REQUIRED IMPORTED_TARGET aravis-0.8)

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
add_subdirectory(live)
add_subdirectory(tools)
if(VFIX_FUZZ)
  add_subdirectory(fuzz)
endif()
add_subdirectory(tests)
