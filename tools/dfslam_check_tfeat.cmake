# dfslam_check_tfeat: both TFeat executors on the patches of a .dfpatch file (docs/training.md).
dfslam_add_tool(dfslam_check_tfeat
  SRCS dfslam_check_tfeat.cc make_patches/patch_dataset.cc
  DEPS dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
target_include_directories(dfslam_check_tfeat PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
