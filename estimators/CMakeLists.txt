# cmn_estimators: the pure cores (no I/O, no threads, no clocks).
file(GLOB CMN_ESTIMATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cmn_estimators ${CMN_ESTIMATOR_SOURCES})
target_include_directories(cmn_estimators PUBLIC ${PROJECT_SOURCE_DIR})
# No OpenCV: the image passes the estimators need are in distance_transform.cpp, so that cmnd
# does not pull OpenCV onto a robot through them.
target_link_libraries(cmn_estimators PUBLIC Eigen3::Eigen PRIVATE cmn_warnings)

# cmn_rgb_model: the RGB panorama network's contract, checks and loader (issue 13), no OpenCV; the
# network runs in the plugin cmn-rgb-dnn.so (OpenCV's DNN, package cmn-rgb: issue 14), which it
# finds beside the executable (../lib/cmn, the build tree) or where the package installs it.
include(GNUInstallDirs)
set(CMN_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/cmn)  # /usr/lib/<triplet>/cmn
add_library(cmn_rgb_model ${CMAKE_CURRENT_SOURCE_DIR}/rgb/rgb_occupancy_model.cpp ${CMAKE_CURRENT_SOURCE_DIR}/rgb/onnx_io.cpp)
target_link_libraries(cmn_rgb_model PUBLIC cmn_estimators PRIVATE ${CMAKE_DL_LIBS} cmn_warnings)
target_compile_definitions(cmn_rgb_model PRIVATE CMN_PLUGIN_INSTALL_DIR="${CMN_PLUGIN_INSTALL_DIR}")
add_library(cmn_rgb_dnn MODULE ${CMAKE_CURRENT_SOURCE_DIR}/rgb/dnn/dnn_network.cpp)
target_include_directories(cmn_rgb_dnn PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(cmn_rgb_dnn SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(cmn_rgb_dnn PRIVATE Eigen3::Eigen opencv_core opencv_imgproc opencv_dnn cmn_warnings)
set_target_properties(cmn_rgb_dnn PROPERTIES PREFIX "" OUTPUT_NAME cmn-rgb-dnn
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/cmn)
# Whatever opens a model at run time needs the plugin built.
add_dependencies(cmn_rgb_model cmn_rgb_dnn)

# cmn_map_io: reading and writing maps (files, images, YAML), kept apart from the pure model. No
# OpenCV: it is what cmnd reads its maps with, and libpng is one small package on a robot where
# OpenCV is dozens (issue 14, docs/packaging.md).
find_package(PNG REQUIRED)
file(GLOB CMN_MAP_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/map_io/*.cpp)
set(CMN_MAP_IO_CV_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/map_io/photo.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/map_io/drawing_import.cpp)
list(REMOVE_ITEM CMN_MAP_IO_SOURCES ${CMN_MAP_IO_CV_SOURCES})
add_library(cmn_map_io ${CMN_MAP_IO_SOURCES})
target_link_libraries(cmn_map_io PUBLIC cmn_estimators PRIVATE PNG::PNG yaml-cpp cmn_warnings)

# cmn_map_io_cv: the map I/O that needs OpenCV, for the tools: photos of drawn maps (photo.hpp,
# drawing_import.hpp) and cv::Mat <-> Image / Canvas.
add_library(cmn_map_io_cv ${CMN_MAP_IO_CV_SOURCES})
target_link_libraries(cmn_map_io_cv
  PUBLIC cmn_map_io opencv_core opencv_imgproc
  PRIVATE opencv_imgcodecs cmn_warnings)
target_include_directories(cmn_map_io_cv SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
