# vfix::teleop: the bilateral loop. Today: the energy-tank passivity layer and the delayed
# master-slave channel (the loop, mapping, session and simulated world are still to come).
add_library(vfix_teleop src/energy_tank.cpp)
add_library(vfix::teleop ALIAS vfix_teleop)
target_include_directories(vfix_teleop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_teleop PUBLIC Eigen3::Eigen)
vfix_warnings(vfix_teleop)

vfix_test(test_teleop
  SOURCES test/test_energy_tank.cpp
  LIBS vfix::teleop)
