# dfslam_descbench: ORB / TFeat / SIFT on image pairs with a known homography, and the TFeat
# executor speed benchmark (--speed). See docs/features.md.
dfslam_add_tool(dfslam_descbench
  SRCS dfslam_descbench.cc
  DEPS dfslam::system dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
