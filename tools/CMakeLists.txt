# The vfix command line: thin front ends over the libraries.
add_executable(vfix vfix_main.cpp force_command.cpp)
target_link_libraries(vfix PRIVATE vfix::constraints CLI11::CLI11)
vfix_warnings(vfix)
