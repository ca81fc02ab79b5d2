# Two libraries, neither with OpenCV or PCL:
#  - vfix::constraints_types: the value types perception reports in (Part, PartSet, TriangleMesh
#    and its loader through assimp). Perception depends on this and nothing else of constraints.
#  - vfix::constraints: parts become virtual fixtures (potential fields on points, meshes and
#    occupied space), the task file and the phase logic. Eigen, FCL's companions and OctoMap.
add_library(vfix_constraints_types src/triangle_mesh.cpp)
add_library(vfix::constraints_types ALIAS vfix_constraints_types)
target_include_directories(vfix_constraints_types PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_constraints_types PUBLIC Eigen3::Eigen PRIVATE assimp::assimp)
vfix_warnings(vfix_constraints_types)

add_library(vfix_constraints
  src/distance_grid.cpp
  src/fixture_set.cpp
  src/mesh_distance_field.cpp
  src/mesh_shapes.cpp
  src/occupancy.cpp
  src/parts_csv.cpp
  src/profile.cpp
  src/task_config.cpp
  src/task_phase.cpp)
add_library(vfix::constraints ALIAS vfix_constraints)
target_include_directories(vfix_constraints PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_constraints
  PUBLIC Eigen3::Eigen vfix::constraints_types
  PRIVATE vfix::core octomap yaml-cpp)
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
  LIBS vfix::constraints vfix_test_support fcl octomap
  LABELS unit)
target_include_directories(test_constraints SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_definitions(test_constraints PRIVATE VFIX_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

vfix_benchmark(vfix_bench_constraints
  SOURCES bench/bench_constraints.cpp
  LIBS vfix::constraints vfix_test_support fcl octomap)
target_include_directories(vfix_bench_constraints SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
