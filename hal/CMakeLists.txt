# cmn_hal: hardware abstraction: the device interfaces, the simulator backend (hal/sim/) and the
# scriptable mock (hal/mock/).
file(GLOB_RECURSE CMN_HAL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(CMN_HAL_SOURCES)
  add_library(cmn_hal ${CMN_HAL_SOURCES})
  target_link_libraries(cmn_hal PUBLIC cmn_map_io Threads::Threads PRIVATE cmn_warnings)
else()
  add_library(cmn_hal INTERFACE)
  target_link_libraries(cmn_hal INTERFACE cmn_map_io)
endif()
