# dfslam_make_patches: TFeat training patches (docs/training.md). The generator lives in
# tools/make_patches/ (tool-only code: it is not part of the SLAM library).
dfslam_add_tool(dfslam_make_patches
  SRCS dfslam_make_patches.cc
       make_patches/patch_dataset.cc
       make_patches/view_synthesis.cc
       make_patches/scene_patches.cc
       make_patches/dataset_builder.cc
  DEPS dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS})
target_include_directories(dfslam_make_patches PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
