# A tiny external project that uses an installed dfslam through find_package, as users do.
cmake_minimum_required(VERSION 3.16)
project(dfslam_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(dfslam REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE dfslam::dfslam)
