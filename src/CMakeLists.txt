# One target per module, lowest first. A module may only link modules above it in this file.
dfslam_add_library(util
  SRCS util/error.cc util/file.cc util/logging.cc util/text.cc util/timer.cc util/types.cc
  PUBLIC_DEPS glog::glog Threads::Threads)

dfslam_add_library(geometry
  SRCS geometry/camera.cc geometry/rigid3.cc geometry/two_view.cc geometry/two_view_motion.cc geometry/two_view_refine.cc
  PUBLIC_DEPS dfslam::util Eigen3::Eigen)

# Further modules register themselves from their own CMake fragments so that parallel work on
# different modules does not conflict in this file.
foreach(order IN ITEMS io eval synth feature vocabulary map match optim mapping tracking loop system
                      viewer)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${order}/module.cmake")
    include("${CMAKE_CURRENT_SOURCE_DIR}/${order}/module.cmake")
  endif()
endforeach()

# Everything, for users who do not want to pick modules: find_package(dfslam) + dfslam::dfslam.
add_library(dfslam INTERFACE)
add_library(dfslam::dfslam ALIAS dfslam)
target_link_libraries(dfslam INTERFACE ${DFSLAM_EXPORT_TARGETS})
install(TARGETS dfslam EXPORT dfslamTargets)
