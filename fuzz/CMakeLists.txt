# libFuzzer targets for every parser and decoder that reads bytes from outside (clang only:
# scripts/fuzz.sh configures build-fuzz/ with -DVFIX_FUZZ=ON). Every object of this tree is
# instrumented for coverage with AddressSanitizer + UndefinedBehaviorSanitizer; the perception
# parsers are compiled here from their sources so that the tree builds no PCL.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "VFIX_FUZZ needs clang (scripts/fuzz.sh sets CC=clang CXX=clang++)")
endif()

add_library(vfix_fuzz_perception_parsers STATIC
  ../perception/src/dataset.cpp
  ../perception/src/detector_config.cpp
  ../perception/src/disparity.cpp
  ../perception/src/stereo_calibration.cpp)
target_include_directories(vfix_fuzz_perception_parsers PUBLIC ../perception/include PRIVATE ../perception/src)
target_include_directories(vfix_fuzz_perception_parsers SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vfix_fuzz_perception_parsers
  PUBLIC vfix::constraints_types opencv_core opencv_imgcodecs opencv_imgproc opencv_calib3d Eigen3::Eigen
  PRIVATE vfix::core yaml-cpp)

function(vfix_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${name} PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
endfunction()

vfix_fuzz_target(fuzz_fri_packets vfix::drivers)
vfix_fuzz_target(fuzz_rdt vfix::drivers)
vfix_fuzz_target(fuzz_robotiq_status vfix::drivers)
vfix_fuzz_target(fuzz_task_yaml vfix::constraints vfix_fuzz_perception_parsers)
# live.yaml's reader alone (the live session's library would bring perception and PCL in).
add_library(vfix_fuzz_live_config STATIC ../live/src/live_config.cpp)
target_include_directories(vfix_fuzz_live_config PUBLIC ../live/include)
target_link_libraries(vfix_fuzz_live_config PUBLIC vfix::drivers vfix::cameras Eigen3::Eigen PRIVATE vfix::core yaml-cpp)
vfix_fuzz_target(fuzz_live_yaml vfix_fuzz_live_config)
vfix_fuzz_target(fuzz_camera_info vfix_fuzz_perception_parsers)
vfix_fuzz_target(fuzz_opencv_calibration vfix_fuzz_perception_parsers)
vfix_fuzz_target(fuzz_parts_csv vfix::constraints)
vfix_fuzz_target(fuzz_dataset vfix_fuzz_perception_parsers)
vfix_fuzz_target(fuzz_mesh vfix::constraints_types)
# The bag check alone (pure C++: the fuzz tree needs no ROS).
add_library(vfix_fuzz_bag_check STATIC ../ros/src/bag_check.cpp)
target_include_directories(vfix_fuzz_bag_check PUBLIC ../ros/include)
target_link_libraries(vfix_fuzz_bag_check PUBLIC vfix_fuzz_perception_parsers)
vfix_fuzz_target(fuzz_bag vfix_fuzz_bag_check)
