# Feature layer: pyramid, FAST grid + quadtree detector, ORB, matcher kernels, extractor factory,
# and TFeat. Paths are relative to src/.

# Core (detector, ORB, matching, factory).
set(DFSLAM_FEATURE_SRCS
  feature/pyramid.cc
  feature/options.cc
  feature/detector.cc
  feature/quadtree.cc
  feature/orb.cc
  feature/orb_pattern.cc
  feature/orb_pattern_generator.cc
  feature/distance.cc
  feature/matcher.cc
  feature/match_kernels_scalar.cc
  feature/match_kernels_avx2.cc
  feature/match_kernels_avx512.cc
  feature/extractor.cc
)

# TFeat (patch cutter, model loading, executors): list its sources here, one per line. While the
# list is empty, FeatureExtractor::Create(kTFeat) throws SettingsError ("not available").
set(DFSLAM_FEATURE_TFEAT_SRCS
  feature/patch.cc
  feature/patch_kernels_avx512.cc
  feature/onnx_model.cc
  feature/tfeat_model.cc
  feature/tfeat_kernels_scalar.cc
  feature/tfeat_kernels_avx2.cc
  feature/tfeat_kernels_avx512.cc
  feature/tfeat_kernels_lowp.cc
  feature/tfeat_quantize.cc
  feature/tfeat_precision.cc
  feature/tfeat_native.cc
  feature/tfeat_opencv.cc
  feature/tfeat.cc
  feature/onnx_descriptor.cc
)

dfslam_add_library(feature
  SRCS ${DFSLAM_FEATURE_SRCS} ${DFSLAM_FEATURE_TFEAT_SRCS}
  PUBLIC_DEPS dfslam::geometry ${OpenCV_LIBS}
  PRIVATE_DEPS Threads::Threads)
# The patch cutter's SIMD rows must round as its scalar loop does (bit-identical patches): no
# fused multiply-adds in either, whatever -march a user builds with.
set_source_files_properties(feature/patch.cc feature/patch_kernels_avx512.cc
  PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
if(DFSLAM_FEATURE_TFEAT_SRCS)
  target_compile_definitions(dfslam_feature PUBLIC DFSLAM_HAVE_TFEAT=1)
endif()
