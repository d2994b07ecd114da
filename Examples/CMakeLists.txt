# Example binaries: thin main()s over library calls.
# (dfslam::system only for ExtractorOptionsFromSettings, the one Settings -> extractor mapping.)
if(TARGET dfslam_io AND TARGET dfslam_feature AND TARGET dfslam_system)
  dfslam_add_tool(rgbd_odometry_tum SRCS rgbd_odometry_tum.cc
    DEPS dfslam::system dfslam::io dfslam::feature dfslam::geometry ${OpenCV_LIBS})
endif()

# The ORB-SLAM2-style SLAM examples (docs/examples.md), once the System exists. They share the
# command line, the frame loop and the report (example_common.h).
if(TARGET dfslam_system)
  add_library(dfslam_example_common STATIC example_common.cc example_viewer.cc)
  target_link_libraries(dfslam_example_common PUBLIC dfslam::system dfslam::io dfslam::util
                                                     dfslam::viewer)
  target_include_directories(dfslam_example_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  dfslam_set_warnings(dfslam_example_common)
  foreach(example IN ITEMS mono_tum rgbd_tum mono_euroc stereo_euroc mono_kitti stereo_kitti)
    dfslam_add_tool(${example} SRCS ${example}.cc DEPS dfslam_example_common)
  endforeach()
endif()
