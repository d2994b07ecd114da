# dfslam_loop_benchmark: ATE with loop closing on / off on the rendered loop sequences, ORB and
# TFeat (docs/loop_closing.md).
dfslam_add_tool(dfslam_loop_benchmark SRCS dfslam_loop_benchmark.cc
  DEPS dfslam::system dfslam::synth dfslam::eval dfslam::util)
