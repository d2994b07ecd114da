# dfslam_descriptor_distances: distance distributions of true / false correspondences for ORB
# and TFeat on randomly warped training photographs (the Matcher.* defaults). docs/features.md.
dfslam_add_tool(dfslam_descriptor_distances
  SRCS dfslam_descriptor_distances.cc
  DEPS dfslam::system dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
