# Example binaries: thin main()s over library calls.
if(TARGET dfslam_io AND TARGET dfslam_feature)
  dfslam_add_tool(rgbd_odometry_tum SRCS rgbd_odometry_tum.cc
    DEPS dfslam::io dfslam::feature dfslam::geometry ${OpenCV_LIBS})
endif()
