# io: settings files, dataset readers, trajectory formats. Uses only util and geometry.
dfslam_add_library(io
  SRCS io/settings.cc io/settings_writer.cc io/stereo_rectifier.cc io/trajectory_io.cc
       io/dataset_reader.cc io/tum_dataset.cc io/euroc_dataset.cc io/kitti_dataset.cc
       io/text_util.cc io/map_id_io.cc
  PUBLIC_DEPS dfslam::geometry opencv_core
  PRIVATE_DEPS opencv_imgcodecs opencv_imgproc opencv_calib3d)
