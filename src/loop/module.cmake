# Loop closing (ORB-SLAM2 LoopClosing): Sim3 solver, stateless detection / Sim3 / correction /
# global-BA steps and the LoopCloser thread shell (docs/loop_closing.md).
dfslam_add_library(loop
  SRCS loop/sim3_solver.cc
       loop/loop_detection.cc
       loop/loop_sim3.cc
       loop/loop_correction.cc
       loop/map_merge.cc
       loop/global_bundle_adjustment.cc
       loop/loop_closing.cc
  PUBLIC_DEPS dfslam::mapping dfslam::match dfslam::optim dfslam::map dfslam::vocabulary
              dfslam::geometry)
