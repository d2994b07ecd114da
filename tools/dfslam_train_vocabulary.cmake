# dfslam_train_vocabulary: trains .dfvoc vocabularies with the runtime feature extractor and
# measures place recognition on sequences with ground truth (docs/vocabulary.md).
dfslam_add_tool(dfslam_train_vocabulary
  SRCS dfslam_train_vocabulary.cc
  DEPS dfslam::system dfslam::vocabulary dfslam::feature dfslam::io dfslam::util
       opencv_core opencv_imgproc opencv_imgcodecs)
