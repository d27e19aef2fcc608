# cmn_rt: real-time machinery and the control law (docs/DESIGN.md §2-3). Nothing here allocates,
# locks or blocks on the control thread once running.
file(GLOB_RECURSE CMN_RT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(CMN_RT_SOURCES)
  add_library(cmn_rt ${CMN_RT_SOURCES})
  target_link_libraries(cmn_rt PUBLIC cmn_estimators cmn_hal_iface Threads::Threads PRIVATE cmn_warnings)
else()
  add_library(cmn_rt INTERFACE)
  target_link_libraries(cmn_rt INTERFACE cmn_estimators cmn_hal_iface Threads::Threads)
endif()
