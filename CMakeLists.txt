cmake_minimum_required(VERSION 3.16)
project(dfslam VERSION 0.1.0 LANGUAGES C CXX)

# dfslam: ORB-SLAM2-style visual SLAM with swappable descriptors (ORB / TFeat).
# One CMake target per module; dependency direction (lowest first) is
#   util -> geometry -> feature -> vocabulary -> map -> match -> optim
#        -> tracking / mapping / loop -> system,
# with io, eval and synth using only util and geometry.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DFSLAM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DFSLAM_BUILD_TOOLS "Build the command-line tools and examples" ON)
option(DFSLAM_WERROR "Treat warnings as errors" OFF)
# Sanitizer build (docs/sanitizers.md): thread, address, undefined or address,undefined; empty
# (default) is off.
set(DFSLAM_SANITIZE "" CACHE STRING "Sanitizer for library, tests, tools and examples: thread, address, undefined, address,undefined or empty")
# libFuzzer harnesses of every file reader (fuzz/, docs/sanitizers.md); needs clang.
option(DFSLAM_FUZZ "Build the libFuzzer targets (clang only)" OFF)
# Never add -march=native to the whole build: Eigen objects crossing into Debian's prebuilt
# libraries (Ceres, OpenCV) must agree on alignment. Hot kernels use runtime CPU dispatch.

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
include(DfslamHelpers)
dfslam_setup_sanitizer()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d dnn)
find_package(Ceres 2.0 REQUIRED)
find_package(glog QUIET CONFIG)
if(NOT TARGET glog::glog)
  # Debian 12's glog has no CMake config; Ceres' config provides the target in that case.
  find_library(GLOG_LIBRARY glog REQUIRED)
  add_library(glog::glog UNKNOWN IMPORTED)
  set_target_properties(glog::glog PROPERTIES IMPORTED_LOCATION "${GLOG_LIBRARY}")
endif()

add_subdirectory(src)

if(DFSLAM_BUILD_TOOLS)
  add_subdirectory(tools)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/Examples/CMakeLists.txt")
    add_subdirectory(Examples)
  endif()
endif()

if(DFSLAM_FUZZ)
  add_subdirectory(fuzz)
endif()

if(DFSLAM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

dfslam_install_package()
