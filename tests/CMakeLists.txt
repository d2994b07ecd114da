# Shared test helpers (temporary folders, paths to optional real data, Eigen matchers).
add_library(dfslam_testing STATIC testing/test_support.cc)
target_include_directories(dfslam_testing PUBLIC ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dfslam_testing PUBLIC dfslam::dfslam GTest::gtest)
target_compile_definitions(dfslam_testing PUBLIC
  DFSLAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DFSLAM_BINARY_DIR="${PROJECT_BINARY_DIR}")

# The slowest accuracy tests on rendered sequences (label slow_accuracy besides their module's;
# the sanitizer stage leaves them out: docs/sanitizers.md, "Test selection"): place recognition
# over the TUM and EuRoC loops (120-260 s each under ASan) and the rendered RGB-D / monocular
# tracking runs (47-129 s each). The keyframe database and tracker they drive stay checked by
# KeyFrameDatabaseTest, RgbdTrackingTest, MonocularTrackingTest, RelocalizationTest and others.
set(slow_accuracy_vocabulary "PlaceRecognitionTest.*")
set(slow_accuracy_tracking "Descriptors/RenderedRgbdTest.*")

# One test binary per module: tests/<module>/*_test.cc (the layout mirrors src/).
foreach(module IN ITEMS util geometry io eval synth feature vocabulary map match optim
                        tracking mapping loop system viewer)
  if(IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/${module}")
    dfslam_add_test_module(${module} DEPS dfslam::dfslam GTest::gtest_main
                           SLOW_ACCURACY "${slow_accuracy_${module}}")
  endif()
endforeach()

# The shared driver of the example binaries (Examples/example_common.h): tests/examples.
if(TARGET dfslam_example_common AND IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/examples")
  dfslam_add_test_module(examples DEPS dfslam::dfslam dfslam_example_common GTest::gtest_main)
endif()

# Readers of tool-only file formats (tools/make_patches/patch_dataset.cc): tests/tools.
if(DFSLAM_BUILD_TOOLS AND IS_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}/tools")
  dfslam_add_test_module(tools DEPS dfslam::dfslam GTest::gtest_main)
  target_sources(dfslam_tools_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/make_patches/patch_dataset.cc)
  target_include_directories(dfslam_tools_test PRIVATE ${PROJECT_SOURCE_DIR}/tools)
endif()

# The installed package works from an external project (find_package(dfslam)). The consumer is
# built with this build's C++ compiler and, in a sanitizer or fuzz build, with the same
# -fsanitize flags: instrumented libraries need the sanitizer runtime in the program that links
# them (undefined __asan_* / __ubsan_* / __sanitizer_cov_* symbols otherwise), as they would in a
# user's project.
set(dfslam_consumer_flags "")
if(DFSLAM_SANITIZE)
  string(APPEND dfslam_consumer_flags " -fsanitize=${DFSLAM_SANITIZE}")
endif()
if(DFSLAM_FUZZ)
  string(APPEND dfslam_consumer_flags " -fsanitize=fuzzer-no-link")
endif()
add_test(NAME install.find_package
  COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${PROJECT_BINARY_DIR}/install_test -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
          "-DCONSUMER_FLAGS=${dfslam_consumer_flags}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install.find_package PROPERTIES LABELS install TIMEOUT 600)

# The TFeat training pipeline end to end on a tiny procedural dataset (docs/training.md, Tests).
# Skipped (exit 77) without torch / onnx / cv2 in /usr/bin/python3 (install_deps.sh --training).
if(TARGET dfslam_make_patches AND TARGET dfslam_check_tfeat)
  add_test(NAME training.train_tfeat_smoke
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/training/train_tfeat_smoke.sh
            --make-patches $<TARGET_FILE:dfslam_make_patches>
            --check-tool $<TARGET_FILE:dfslam_check_tfeat>)
  set_tests_properties(training.train_tfeat_smoke PROPERTIES
    LABELS training TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()

# The generic ONNX descriptor end to end (issue 20): a random network of an architecture dfslam
# does not ship, its thresholds and vocabulary made by the tools, a rendered sequence through
# rgbd_tum, and the errors of mismatching settings. Skipped (77) without numpy / onnx.
if(TARGET rgbd_tum AND TARGET dfslam_synth_cli AND TARGET dfslam_train_vocabulary AND
   TARGET dfslam_descriptor_distances AND TARGET dfslam_eval)
  add_test(NAME feature.onnx_descriptor_end_to_end
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/feature/onnx_descriptor_end_to_end.py
            --bin-dir ${PROJECT_BINARY_DIR} --source-dir ${PROJECT_SOURCE_DIR})
  set_tests_properties(feature.onnx_descriptor_end_to_end PROPERTIES
    LABELS feature TIMEOUT 600 SKIP_RETURN_CODE 77)
endif()

# The live viewer and the offline report in headless Chromium (tests/viewer/browser_test.py,
# docs/viewer.md). Skipped (77) without Chromium / chromium-driver / Selenium, except under CI=true.
if(TARGET dfslam_report AND TARGET rgbd_tum AND TARGET dfslam_synth_cli)
  add_test(NAME viewer.browser
    COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/browser_test.py
            --synth $<TARGET_FILE:dfslam_synth_cli> --rgbd-tum $<TARGET_FILE:rgbd_tum>
            --report $<TARGET_FILE:dfslam_report>
            --vocabulary ${PROJECT_SOURCE_DIR}/Vocabulary/orb.dfvoc
            --out ${PROJECT_BINARY_DIR}/viewer_browser_test)
  set_tests_properties(viewer.browser PROPERTIES LABELS viewer TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()

# System-level regression test on rendered sequences (tests/regression/CMakeLists.txt).
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/regression/CMakeLists.txt")
  add_subdirectory(regression)
endif()

# The benchmark suite's merge does not depend on job scheduling: a small deterministic suite run
# sequentially and through GNU parallel's multi-host path gives byte-identical reports
# (tests/benchmark/suite_merge_test.sh, docs/benchmarks.md "Scale-out"). Skipped (77) without
# GNU parallel, except under CI=true.
if(TARGET rgbd_tum AND TARGET stereo_euroc AND TARGET stereo_kitti AND TARGET dfslam_synth_cli
   AND TARGET dfslam_eval_cli)
  add_test(NAME benchmark.suite_merge
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/benchmark/suite_merge_test.sh
            --build-dir ${PROJECT_BINARY_DIR} --work ${PROJECT_BINARY_DIR}/suite_merge_test)
  set_tests_properties(benchmark.suite_merge PROPERTIES LABELS benchmark TIMEOUT 600
                       SKIP_RETURN_CODE 77)
endif()
