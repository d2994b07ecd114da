# dfslam_learn_orb_pattern: learns the ORB test pattern (rBRIEF) from photographs and measures
# the compiled one (--eval). See docs/orb_pattern.md.
dfslam_add_tool(dfslam_learn_orb_pattern
  SRCS dfslam_learn_orb_pattern.cc
  DEPS dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
