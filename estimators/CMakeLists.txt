# cmn_estimators: the pure cores (no I/O, no threads, no clocks).
file(GLOB CMN_ESTIMATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cmn_estimators ${CMN_ESTIMATOR_SOURCES})
target_include_directories(cmn_estimators PUBLIC ${PROJECT_SOURCE_DIR})
# OpenCV's imgproc only inside (the distance transform of signed_distance_field.cpp): no OpenCV
# type appears in an estimator's header.
target_link_libraries(cmn_estimators PUBLIC Eigen3::Eigen PRIVATE opencv_core opencv_imgproc cmn_warnings)
target_include_directories(cmn_estimators SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# cmn_rgb_model: the RGB panorama network through OpenCV's DNN (issue 13), apart so that only
# what runs a model links opencv_dnn (and its protobuf).
file(GLOB CMN_RGB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rgb/*.cpp)
add_library(cmn_rgb_model ${CMN_RGB_SOURCES})
target_link_libraries(cmn_rgb_model PUBLIC cmn_estimators PRIVATE opencv_core opencv_imgproc opencv_dnn cmn_warnings)
target_include_directories(cmn_rgb_model SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# cmn_map_io: reading and writing maps (files, images, YAML), kept apart from the pure model. No
# OpenCV: it is what cmnd reads its maps with, and libpng is one small package on a robot where
# OpenCV is dozens (issue 14, docs/packaging.md).
find_package(PNG REQUIRED)
file(GLOB CMN_MAP_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/map_io/*.cpp)
set(CMN_MAP_IO_CV_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/map_io/photo.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/map_io/drawing_import.cpp
  # moves to cmn_map_io when render.cpp draws on Canvas
  ${CMAKE_CURRENT_SOURCE_DIR}/map_io/render.cpp)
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
