# Bag-of-words vocabulary (k-means tree, TF-IDF, .dfvoc files) and the keyframe database.
# Uses only util and the header-only descriptor types of feature (dfslam/feature/descriptors.h),
# so it links OpenCV core and nothing of the feature library.
dfslam_add_library(vocabulary
  SRCS vocabulary/bow_vector.cc
       vocabulary/descriptor_kernels.cc
       vocabulary/kmeans.cc
       vocabulary/keyframe_database.cc
       vocabulary/vocabulary.cc
       vocabulary/vocabulary_file.cc
       vocabulary/vocabulary_training.cc
       vocabulary/vocabulary_tree.cc
  PUBLIC_DEPS dfslam::util opencv_core)
