# vfix::perception: from stereo pairs to parts in the robot base frame (OpenCV, PCL).
add_library(vfix_perception
  src/cad_matcher.cpp
  src/chessboard_calibration.cpp
  src/colour_blob.cpp
  src/dataset.cpp
  src/detector_config.cpp
  src/evaluation.cpp
  src/geometry.cpp
  src/disparity.cpp
  src/part_detector.cpp
  src/part_detector_bolts.cpp
  src/part_detector_fixture.cpp
  src/part_tracker.cpp
  src/stereo_calibration.cpp
  src/stereo_rectifier.cpp)
add_library(vfix::perception ALIAS vfix_perception)
target_include_directories(vfix_perception PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_perception
  PUBLIC opencv_core Eigen3::Eigen vfix::constraints_types
  PRIVATE vfix::core opencv_imgproc opencv_imgcodecs opencv_calib3d yaml-cpp
          pcl_common pcl_filters pcl_search pcl_kdtree pcl_sample_consensus pcl_segmentation pcl_io pcl_io_ply
          pcl_features pcl_registration)
target_include_directories(vfix_perception SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# PCL stays private: only src/ files include it (they are slow to compile).
target_include_directories(vfix_perception SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_link_directories(vfix_perception PRIVATE ${PCL_LIBRARY_DIRS})
vfix_warnings(vfix_perception)
# GCC 12 reports -Warray-bounds inside Eigen's SSE code as PCL's registration instantiates it.
set_source_files_properties(src/cad_matcher.cpp PROPERTIES COMPILE_OPTIONS -Wno-array-bounds)

vfix_test(test_perception
  SOURCES
    test/test_stereo_calibration.cpp
    test/test_dataset.cpp
    test/test_disparity.cpp
    test/test_chessboard_calibration.cpp
    test/test_cad_matcher.cpp
    test/test_cloud_stages.cpp
    test/test_part_tracker.cpp
    test/test_geometry.cpp
    test/test_colour_part.cpp
  LIBS vfix::perception vfix::constraints vfix_test_support opencv_imgproc opencv_imgcodecs opencv_calib3d
  LABELS unit)
target_include_directories(test_perception PRIVATE src)  # the internal geometry has its own test
# Real images shipped by Debian's opencv-doc (installed by scripts/install-deps.sh).
target_compile_definitions(test_perception PRIVATE VFIX_OPENCV_DATA="${VFIX_OPENCV_DATA}"
                                                  VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

vfix_benchmark(vfix_bench_perception
  SOURCES bench/bench_perception.cpp
  LIBS vfix::perception opencv_imgcodecs opencv_imgproc opencv_calib3d)
target_compile_definitions(vfix_bench_perception PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
