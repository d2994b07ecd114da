# System facade: settings -> components, image checks, frames per sensor, threads /
# deterministic mode, trajectories. Waits for the SLAM core modules it is built on.
if(TARGET dfslam::tracking AND TARGET dfslam::mapping AND TARGET dfslam::match)
  dfslam_add_library(system
    SRCS system/system.cc system/system_setup.cc system/trajectory_builder.cc
    PUBLIC_DEPS dfslam::tracking dfslam::mapping dfslam::match dfslam::io dfslam::feature
                dfslam::vocabulary dfslam::map
    PRIVATE_DEPS dfslam::loop Threads::Threads)
else()
  message(STATUS "dfslam: system module skipped until tracking, mapping and match exist")
endif()
