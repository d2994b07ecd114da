# dfslam_synth: renders named synthetic sequences (TUM / EuRoC layouts) and measures realism
# statistics. The target is dfslam_synth_cli because dfslam_synth is the synth library's target;
# the binary is still called dfslam_synth.
dfslam_add_tool(dfslam_synth_cli SRCS dfslam_synth.cc DEPS dfslam::synth dfslam::io ${OpenCV_LIBS})
set_target_properties(dfslam_synth_cli PROPERTIES OUTPUT_NAME dfslam_synth)
