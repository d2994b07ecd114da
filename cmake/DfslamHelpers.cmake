# Helpers shared by every module, tool and test. Keep all target conventions here.

set(DFSLAM_EXPORT_TARGETS "" CACHE INTERNAL "")

# Sanitizer flags (DFSLAM_SANITIZE, docs/sanitizers.md) for every target defined after this call.
# Sources matching DFSLAM_SANITIZE_EXEMPT are compiled without the sanitizer: distance.cc and
# match_kernels_scalar.cc hold GNU ifunc dispatch (target_clones), whose resolvers the loader runs
# before the sanitizer runtime is up (the process crashed at load); the other SIMD kernel files are
# pure arithmetic on buffers owned by the calling thread, and instrumenting them would make TFeat
# runs much slower still.
set(DFSLAM_SANITIZE_EXEMPT
  "feature/distance\\.cc$;feature/match_kernels_[a-z0-9]+\\.cc$;feature/tfeat_kernels_[a-z0-9]+\\.cc$")
macro(dfslam_setup_sanitizer)
  if(DFSLAM_SANITIZE)
    if(NOT DFSLAM_SANITIZE MATCHES "^(thread|address|undefined|address,undefined|undefined,address)$")
      message(FATAL_ERROR "DFSLAM_SANITIZE must be thread, address, undefined, address,undefined "
                          "or empty, not '${DFSLAM_SANITIZE}'")
    endif()
    add_compile_options(-fsanitize=${DFSLAM_SANITIZE} -fno-omit-frame-pointer)
    add_link_options(-fsanitize=${DFSLAM_SANITIZE})
    if(DFSLAM_SANITIZE MATCHES "undefined")
      # Any UBSan report aborts the process, so a test or CI run cannot pass with one.
      add_compile_options(-fno-sanitize-recover=undefined)
    endif()
    message(STATUS "dfslam: building with -fsanitize=${DFSLAM_SANITIZE}")
  endif()
  if(DFSLAM_FUZZ)
    if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
      message(FATAL_ERROR "DFSLAM_FUZZ needs clang (libFuzzer): configure with "
                          "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
    endif()
    # Coverage instrumentation for libFuzzer everywhere; only the fuzz targets link its main().
    add_compile_options(-fsanitize=fuzzer-no-link)
    add_link_options(-fsanitize=fuzzer-no-link)
    message(STATUS "dfslam: building the libFuzzer targets (fuzz/)")
  endif()
endmacro()

# The flags that turn off what dfslam_setup_sanitizer added, for DFSLAM_SANITIZE_EXEMPT sources.
function(dfslam_sanitizer_off_flags out)
  set(flags "")
  if(DFSLAM_SANITIZE)
    list(APPEND flags "-fno-sanitize=${DFSLAM_SANITIZE}")
  endif()
  if(DFSLAM_FUZZ)
    list(APPEND flags "-fno-sanitize=fuzzer-no-link")
  endif()
  set(${out} "${flags}" PARENT_SCOPE)
endfunction()

function(dfslam_sanitizer_exempt_sources)
  dfslam_sanitizer_off_flags(off)
  if(NOT off)
    return()
  endif()
  foreach(src IN LISTS ARGN)
    foreach(pattern IN LISTS DFSLAM_SANITIZE_EXEMPT)
      if(src MATCHES "${pattern}")
        set_source_files_properties(${src} PROPERTIES COMPILE_OPTIONS "${off}")
      endif()
    endforeach()
  endforeach()
endfunction()

function(dfslam_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wno-unused-parameter)
  if(DFSLAM_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# dfslam_add_library(<module> SRCS ... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Creates target dfslam_<module> (alias dfslam::<module>), installed and exported.
function(dfslam_add_library module)
  cmake_parse_arguments(ARG "" "" "SRCS;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  set(target dfslam_${module})
  add_library(${target} ${ARG_SRCS})
  add_library(dfslam::${module} ALIAS ${target})
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${module})
  dfslam_set_warnings(${target})
  dfslam_sanitizer_exempt_sources(${ARG_SRCS})
  install(TARGETS ${target} EXPORT dfslamTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  set(DFSLAM_EXPORT_TARGETS ${DFSLAM_EXPORT_TARGETS} ${target} CACHE INTERNAL "")
endfunction()

# dfslam_add_tool(<name> SRCS ... DEPS ...): a thin main() over library calls, installed.
function(dfslam_add_tool name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  dfslam_set_warnings(${name})
  install(TARGETS ${name} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endfunction()

# dfslam_add_test_module(<module> [DEPS ...] [SLOW_ACCURACY <gtest filter>]): one GoogleTest
# binary per module built from tests/<module>/*_test.cc, each test registered with CTest under the
# label <module>. The tests matching SLOW_ACCURACY (a --gtest_filter pattern) also get the label
# slow_accuracy, which the sanitizer stage leaves out (docs/sanitizers.md, "Test selection").
function(dfslam_add_test_module module)
  cmake_parse_arguments(ARG "" "SLOW_ACCURACY" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cc")
  if(NOT srcs)
    return()
  endif()
  set(target dfslam_${module}_test)
  add_executable(${target} ${srcs})
  target_link_libraries(${target} PRIVATE dfslam_testing ${ARG_DEPS} GTest::gtest GTest::gmock)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
  dfslam_set_warnings(${target})
  if(NOT ARG_SLOW_ACCURACY)
    gtest_discover_tests(${target}
      WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
      PROPERTIES LABELS ${module}
      DISCOVERY_TIMEOUT 60)
    return()
  endif()
  # Two complementary discoveries of the same binary: every test is registered exactly once.
  gtest_discover_tests(${target}
    TEST_FILTER "-${ARG_SLOW_ACCURACY}"
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    PROPERTIES LABELS ${module}
    DISCOVERY_TIMEOUT 60)
  gtest_discover_tests(${target}
    TEST_FILTER "${ARG_SLOW_ACCURACY}"
    TEST_LIST ${target}_slow_accuracy
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    PROPERTIES LABELS ${module}
    DISCOVERY_TIMEOUT 60)
  # gtest_discover_tests' PROPERTIES flattens a two-label list ("LABELS vocabulary slow_accuracy"
  # registered the label vocabulary only), so CTest sets both labels after reading the discovered
  # tests: this include file comes after the discovery's own in TEST_INCLUDE_FILES.
  set(labels_file "${CMAKE_CURRENT_BINARY_DIR}/${target}_slow_accuracy_labels.cmake")
  file(WRITE "${labels_file}"
    "if(${target}_slow_accuracy)\n"
    "  set_tests_properties(\${${target}_slow_accuracy} PROPERTIES LABELS \"${module};slow_accuracy\")\n"
    "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${labels_file}")
endfunction()

function(dfslam_install_package)
  include(CMakePackageConfigHelpers)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/dfslam DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT dfslamTargets NAMESPACE dfslam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfslam)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/dfslamConfig.cmake.in
    ${PROJECT_BINARY_DIR}/dfslamConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfslam)
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/dfslamConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/dfslamConfig.cmake
                ${PROJECT_BINARY_DIR}/dfslamConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dfslam)
endfunction()
