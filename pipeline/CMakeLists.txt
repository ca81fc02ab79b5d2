# vfix::pipeline: the perception thread's wiring, shared by the simulated and the live session:
# stereo pairs in (a StereoSource, e.g. a recorded dataset), the detector and tracker, FixtureSets
# published to the loop through a SnapshotChannel. Perception plus constraints; nothing of teleop.
add_library(vfix_pipeline src/part_pipeline.cpp src/fixture_pipeline.cpp src/dataset_stereo_source.cpp)
add_library(vfix::pipeline ALIAS vfix_pipeline)
target_include_directories(vfix_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_pipeline
  PUBLIC vfix::perception vfix::constraints vfix::core vfix::stereo_source opencv_core
  PRIVATE octomap opencv_imgcodecs)
target_include_directories(vfix_pipeline SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
vfix_warnings(vfix_pipeline)

vfix_test(test_pipeline
  SOURCES test/test_fixture_pipeline.cpp test/test_dataset_stereo_source.cpp
  LIBS vfix::pipeline octomap opencv_imgcodecs
  LABELS unit)
target_include_directories(test_pipeline SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_pipeline PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
