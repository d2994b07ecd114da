# Module tracking: the frame tracker (ORB-SLAM2 Tracking minus image handling) as stateless steps
# (initialisers, frame / local-map tracking, keyframe policy, pose-BA adapter) and the thin
# Tracker shell.
dfslam_add_library(tracking
  SRCS tracking/frame_tracking.cc
       tracking/keyframe_policy.cc
       tracking/local_map.cc
       tracking/mono_initializer.cc
       tracking/pnp_ransac.cc
       tracking/pose_adapter.cc
       tracking/relocalization.cc
       tracking/rotation_only.cc
       tracking/stereo_initializer.cc
       tracking/tracker.cc
       tracking/tracker_options.cc
  PUBLIC_DEPS dfslam::mapping dfslam::match dfslam::optim dfslam::map dfslam::vocabulary
              dfslam::geometry
  PRIVATE_DEPS opencv_calib3d)
