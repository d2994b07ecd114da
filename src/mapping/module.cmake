# Local mapping (ORB-SLAM2 LocalMapping): stateless steps (mapping_steps.h) and the thread shell
# LocalMapper (local_mapping.h). Registered only once the match module exists, so that a checkout
# without it still configures.
if(TARGET dfslam::match)
  dfslam_add_library(mapping
    SRCS mapping/local_bundle_adjustment.cc
         mapping/local_mapping.cc
         mapping/mapping_steps.cc
         mapping/triangulation.cc
    PUBLIC_DEPS dfslam::match dfslam::optim dfslam::map dfslam::vocabulary)
else()
  message(WARNING "dfslam: module mapping skipped (needs dfslam::match)")
endif()
