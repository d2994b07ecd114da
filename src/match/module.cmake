# Descriptor searches of the SLAM pipeline (ORB-SLAM2 ORBmatcher + stereo matching), docs/match.md.
dfslam_add_library(match
  SRCS match/search_utils.cc
       match/projection_search.cc
       match/bow_search.cc
       match/initialization_search.cc
       match/stereo_matching.cc
       match/triangulation_search.cc
       match/fuse.cc
       match/sim3_search.cc
  PUBLIC_DEPS dfslam::map dfslam::feature dfslam::geometry)
