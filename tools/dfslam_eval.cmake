# dfslam_eval: ATE / RPE of one or several estimated trajectories against a ground truth.
# The target is dfslam_eval_cli because dfslam_eval is the eval library's target; the binary
# is still called dfslam_eval.
dfslam_add_tool(dfslam_eval_cli SRCS dfslam_eval.cc DEPS dfslam::eval dfslam::io)
set_target_properties(dfslam_eval_cli PROPERTIES OUTPUT_NAME dfslam_eval)
