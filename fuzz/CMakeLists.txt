# libFuzzer harnesses of the file readers (DFSLAM_FUZZ=ON, clang; docs/sanitizers.md, "Fuzzing").
# One executable dfslam_fuzz_<name> per harness <name>_fuzzer.cc, plus dfslam_fuzz_seeds, which
# writes the generated seed files. scripts/fuzz.sh builds and runs them.
add_library(dfslam_fuzz_support STATIC fuzz_support.cc)
target_include_directories(dfslam_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dfslam_fuzz_support PUBLIC dfslam::io dfslam::map dfslam::vocabulary)
dfslam_set_warnings(dfslam_fuzz_support)

# Tool-only readers the harnesses reach (tools/hpatches_homography.h, tools/make_patches/).
add_library(dfslam_fuzz_tool_readers STATIC ${PROJECT_SOURCE_DIR}/tools/make_patches/patch_dataset.cc)
target_include_directories(dfslam_fuzz_tool_readers PUBLIC ${PROJECT_SOURCE_DIR}/tools)
target_link_libraries(dfslam_fuzz_tool_readers PUBLIC dfslam::io dfslam::util)

foreach(name IN ITEMS vocabulary map onnx settings trajectory dataset_index hpatches patch_dataset)
  add_executable(dfslam_fuzz_${name} ${name}_fuzzer.cc)
  target_link_libraries(dfslam_fuzz_${name} PRIVATE dfslam_fuzz_support dfslam_fuzz_tool_readers
                        dfslam::feature)
  target_link_options(dfslam_fuzz_${name} PRIVATE -fsanitize=fuzzer)
  dfslam_set_warnings(dfslam_fuzz_${name})
endforeach()

# The image path into the System (links every module).
add_executable(dfslam_fuzz_image image_fuzzer.cc)
target_link_libraries(dfslam_fuzz_image PRIVATE dfslam_fuzz_support dfslam::dfslam)
target_link_options(dfslam_fuzz_image PRIVATE -fsanitize=fuzzer)
dfslam_set_warnings(dfslam_fuzz_image)

add_executable(dfslam_fuzz_seeds make_seeds.cc)
target_include_directories(dfslam_fuzz_seeds PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(dfslam_fuzz_seeds PRIVATE dfslam_fuzz_support dfslam_fuzz_tool_readers
                      opencv_imgcodecs)
dfslam_set_warnings(dfslam_fuzz_seeds)
