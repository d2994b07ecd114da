# dfslam_soak: RSS, tracking time and map size over a long threaded rendered run
# (scripts/soak.sh, docs/benchmarks.md "Soak").
dfslam_add_tool(dfslam_soak SRCS dfslam_soak.cc
  DEPS dfslam::system dfslam::synth dfslam::util)
