# SLAM map: Frame, KeyFrame, MapPoint, Map (covisibility graph, spanning tree, id issuing).
dfslam_add_library(map
  SRCS map/frame_features.cc
       map/frame.cc
       map/keyframe.cc
       map/map_point.cc
       map/map.cc
       map/map_io.cc map/map_io_load.cc
  PUBLIC_DEPS dfslam::feature dfslam::vocabulary dfslam::geometry)
