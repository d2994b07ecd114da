# Trajectory evaluation: association, Umeyama alignment, ATE, RPE, plots, JSON. Uses only util,
# geometry and OpenCV's core/imgproc/imgcodecs (for the PNG plot).
dfslam_add_library(eval
  SRCS eval/alignment.cc eval/association.cc eval/ate.cc eval/canvas.cc eval/evaluation.cc
       eval/json_writer.cc eval/plot.cc eval/report_json.cc eval/rpe.cc eval/scale_drift.cc
       eval/segments.cc eval/statistics.cc
  PUBLIC_DEPS dfslam::geometry
  PRIVATE_DEPS opencv_core opencv_imgproc opencv_imgcodecs)
