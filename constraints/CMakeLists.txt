# vfix::constraints: parts become virtual fixtures. Eigen, FCL's companions and OctoMap only:
# no OpenCV, no PCL.
add_library(vfix_constraints
  src/distance_grid.cpp
  src/fixture_set.cpp
  src/mesh_distance_field.cpp
  src/mesh_shapes.cpp
  src/occupancy.cpp
  src/parts_csv.cpp
  src/profile.cpp
  src/task_config.cpp
  src/task_phase.cpp
  src/triangle_mesh.cpp)
add_library(vfix::constraints ALIAS vfix_constraints)
target_include_directories(vfix_constraints PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_constraints
  PUBLIC Eigen3::Eigen
  PRIVATE octomap assimp::assimp yaml-cpp)
# octomap's imported target carries no include directory of its own.
target_include_directories(vfix_constraints SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
vfix_warnings(vfix_constraints)

vfix_test(test_constraints
  SOURCES
    test/test_profile.cpp
    test/test_point_fixtures.cpp
    test/test_mesh_fixtures.cpp
    test/test_occupancy.cpp
    test/test_task.cpp
    test/test_parts_csv.cpp
  LIBS vfix::constraints vfix_test_support fcl octomap)
target_include_directories(test_constraints SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_constraints PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# Built on its own so the ThreadSanitizer tree (scripts/test.sh) compiles only this.
# snapshot_channel.hpp is header-only: the test needs no library.
vfix_test(test_snapshot_channel
  SOURCES test/test_snapshot_channel.cpp
  LIBS Threads::Threads)
target_include_directories(test_snapshot_channel PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)

vfix_benchmark(vfix_bench_constraints
  SOURCES bench/bench_constraints.cpp
  LIBS vfix::constraints vfix_test_support fcl octomap)
target_include_directories(vfix_bench_constraints SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
