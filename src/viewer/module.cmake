# Live web viewer (HTTP + server-sent events, cpp-httplib) and the offline report / PLY export.
# The pages and scripts of src/viewer/web/ are compiled in (embed_web_assets.cmake); three.js is
# read at run time from Debian's libjs-three. docs/viewer.md.
find_package(PkgConfig REQUIRED)
pkg_check_modules(DFSLAM_HTTPLIB cpp-httplib)
if(NOT DFSLAM_HTTPLIB_FOUND)
  message(FATAL_ERROR "dfslam: cpp-httplib not found (Debian package libcpp-httplib-dev; "
                      "scripts/install_deps.sh installs it)")
endif()
set(dfslam_web_files scene.js report.html live.html live.js)
set(dfslam_web_dir ${CMAKE_CURRENT_SOURCE_DIR}/viewer/web)
set(dfslam_web_cc ${CMAKE_CURRENT_BINARY_DIR}/viewer/web_assets_data.cc)
list(TRANSFORM dfslam_web_files PREPEND ${dfslam_web_dir}/ OUTPUT_VARIABLE dfslam_web_paths)
list(JOIN dfslam_web_files "," dfslam_web_list)
add_custom_command(OUTPUT ${dfslam_web_cc}
  COMMAND ${CMAKE_COMMAND} -DOUT=${dfslam_web_cc} -DDIR=${dfslam_web_dir}
          -DFILES=${dfslam_web_list} -P ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_web_assets.cmake
  DEPENDS ${dfslam_web_paths} ${CMAKE_CURRENT_SOURCE_DIR}/viewer/embed_web_assets.cmake
  COMMENT "Embedding the viewer's web pages" VERBATIM)
dfslam_add_library(viewer
  SRCS viewer/scene.cc viewer/report.cc viewer/web_assets.cc ${dfslam_web_cc}
       viewer/viewer.cc viewer/http_server.cc
  PUBLIC_DEPS dfslam::system dfslam::map dfslam::eval
  PRIVATE_DEPS ${DFSLAM_HTTPLIB_LINK_LIBRARIES} Threads::Threads)
# httplib.h must see the same feature macros as the library Debian built (ABI).
set_source_files_properties(viewer/http_server.cc PROPERTIES
  COMPILE_OPTIONS "${DFSLAM_HTTPLIB_CFLAGS}")
