# Module optim: Ceres problems of the back end over plain data (motion-only BA, local / global /
# two-view BA, Sim3 refinement, essential-graph pose graph), their residuals and manifolds.
dfslam_add_library(optim
  SRCS optim/bundle_adjustment.cc optim/ceres_util.cc optim/manifolds.cc
       optim/pose_graph.cc optim/pose_optimization.cc optim/sim3_optimization.cc
       optim/solver.cc optim/synthetic_scene.cc
  PUBLIC_DEPS dfslam::geometry Ceres::ceres)
