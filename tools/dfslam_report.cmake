# dfslam_report: offline 3-D report (self-contained HTML) and PLY export (docs/viewer.md).
if(TARGET dfslam::viewer)
  dfslam_add_tool(dfslam_report SRCS dfslam_report.cc DEPS dfslam::viewer dfslam::eval dfslam::io)
endif()
