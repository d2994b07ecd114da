# System-level regression test (docs/benchmarks.md "Regression test"): short rendered sequences run
# through dfslam::System in deterministic mode with ORB and TFeat; each ATE is compared with the
# committed tests/regression/baseline.txt. Built only once the System exists.
if(TARGET dfslam_system AND TARGET dfslam_synth AND TARGET dfslam_eval)
  add_executable(dfslam_regression_test system_regression_test.cc)
  target_link_libraries(dfslam_regression_test PRIVATE dfslam_testing dfslam::dfslam
                        GTest::gtest GTest::gtest_main)
  target_include_directories(dfslam_regression_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(dfslam_regression_test PRIVATE
    DFSLAM_REGRESSION_BASELINE="${CMAKE_CURRENT_SOURCE_DIR}/baseline.txt")
  dfslam_set_warnings(dfslam_regression_test)
  gtest_discover_tests(dfslam_regression_test
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    PROPERTIES LABELS regression TIMEOUT 300
    DISCOVERY_TIMEOUT 60)
endif()
