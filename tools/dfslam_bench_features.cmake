# dfslam_bench_features: timings of detection, ORB, TFeat and matching (docs/features.md).
dfslam_add_tool(dfslam_bench_features SRCS dfslam_bench_features.cc
  DEPS dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
