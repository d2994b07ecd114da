dfslam_add_tool(dfslam_bench_ba SRCS dfslam_bench_ba.cc DEPS dfslam::optim dfslam::io)
