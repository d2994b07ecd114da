# dfslam_bench_onednn: TFeat on oneDNN primitives (fp32 / bf16 / int8) timed against the native
# executors (docs/features.md, "oneDNN vs own kernels"). Optional: built only where oneDNN is
# installed (scripts/install_deps.sh --onednn, Debian's libdnnl-dev). Found by header and
# library, not find_package(dnnl CONFIG): Debian's dnnl-config.cmake also requires the OpenCL
# development files (its GPU runtime) and stops the whole configure without them.
find_path(DFSLAM_DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp)
find_library(DFSLAM_DNNL_LIBRARY dnnl)
find_package(OpenMP QUIET COMPONENTS CXX)  # Debian's oneDNN uses the OpenMP runtime (libgomp)
if(DFSLAM_DNNL_INCLUDE_DIR AND DFSLAM_DNNL_LIBRARY AND OpenMP_CXX_FOUND)
  message(STATUS "dfslam: oneDNN found (${DFSLAM_DNNL_LIBRARY}): building dfslam_bench_onednn")
  dfslam_add_tool(dfslam_bench_onednn
    SRCS dfslam_bench_onednn.cc
    DEPS dfslam::feature dfslam::io dfslam::util ${OpenCV_LIBS} ${DFSLAM_DNNL_LIBRARY}
         OpenMP::OpenMP_CXX)
  target_include_directories(dfslam_bench_onednn PRIVATE ${DFSLAM_DNNL_INCLUDE_DIR})
else()
  message(STATUS "dfslam: oneDNN (oneapi/dnnl/dnnl.hpp, libdnnl) or OpenMP not found: "
                 "dfslam_bench_onednn not built (scripts/install_deps.sh --onednn)")
endif()
