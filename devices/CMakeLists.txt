# What a device is to vfix: the interfaces the loop, the drivers and the simulation share.
#  - vfix::devices: HapticDevice and SlaveRobot with their state types (Eigen only); the 1 kHz
#    loop sees devices only through these.
#  - vfix::stereo_source: StereoSource and StereoFrame (OpenCV's cv::Mat), for the perception
#    thread's image sources.
add_library(vfix_devices INTERFACE)
add_library(vfix::devices ALIAS vfix_devices)
target_include_directories(vfix_devices INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_devices INTERFACE Eigen3::Eigen)

add_library(vfix_stereo_source INTERFACE)
add_library(vfix::stereo_source ALIAS vfix_stereo_source)
target_include_directories(vfix_stereo_source INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vfix_stereo_source INTERFACE opencv_core)
target_include_directories(vfix_stereo_source SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
