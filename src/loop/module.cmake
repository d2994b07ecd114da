# Loop closing (ORB-SLAM2 LoopClosing): Sim3 solver, stateless detection / Sim3 / correction steps
# and the LoopCloser thread shell (docs/loop_closing.md).
dfslam_add_library(loop
  SRCS loop/sim3_solver.cc
  PUBLIC_DEPS dfslam::mapping dfslam::match dfslam::optim dfslam::map dfslam::vocabulary
              dfslam::geometry)
