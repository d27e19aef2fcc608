# cmn_estimators: the pure cores (no I/O, no threads, no clocks).
file(GLOB CMN_ESTIMATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(cmn_estimators ${CMN_ESTIMATOR_SOURCES})
target_include_directories(cmn_estimators PUBLIC ${PROJECT_SOURCE_DIR})
# No OpenCV: the image passes the estimators need are in distance_transform.cpp, so that cmnd
# does not pull OpenCV onto a robot through them.
target_link_libraries(cmn_estimators PUBLIC Eigen3::Eigen PRIVATE cmn_warnings)

# cmn_rgb_model: the RGB panorama network through OpenCV's DNN (issue 13), apart so that only
# what runs a model links opencv_dnn (and its protobuf).
file(GLOB CMN_RGB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rgb/*.cpp)
add_library(cmn_rgb_model ${CMN_RGB_SOURCES})
target_link_libraries(cmn_rgb_model PUBLIC cmn_estimators PRIVATE opencv_core opencv_imgproc opencv_dnn cmn_warnings)
target_include_directories(cmn_rgb_model SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})

# cmn_map_io: reading and writing maps (files, images, YAML), kept apart from the pure model.
file(GLOB CMN_MAP_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/map_io/*.cpp)
add_library(cmn_map_io ${CMN_MAP_IO_SOURCES})
target_link_libraries(cmn_map_io
  PUBLIC cmn_estimators opencv_core opencv_imgproc opencv_imgcodecs
  PRIVATE yaml-cpp cmn_warnings)
target_include_directories(cmn_map_io SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
