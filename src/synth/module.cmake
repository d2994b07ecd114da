# synth: rendered sequences with exact ground truth (procedural textures, scenes of textured
# quads, smooth trajectories, ray-casting renderer, photometric effects, TUM / EuRoC writers).
# Depends only on util and geometry (plus OpenCV core/imgproc/imgcodecs; features2d privately for
# the realism statistics).
dfslam_add_library(synth
  SRCS synth/texture.cc synth/scene.cc synth/renderer.cc synth/motion.cc synth/photometric.cc
       synth/sequence.cc synth/writer.cc synth/realism.cc
  PUBLIC_DEPS dfslam::geometry dfslam::util opencv_core
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs opencv_features2d)
