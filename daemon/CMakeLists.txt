# cmn_daemon: planning and the navigation policy (pure code so far; cmnd itself comes later).
file(GLOB_RECURSE CMN_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(CMN_DAEMON_SOURCES)
  add_library(cmn_daemon ${CMN_DAEMON_SOURCES})
  target_link_libraries(cmn_daemon PUBLIC cmn_estimators cmn_hal PRIVATE cmn_warnings)
else()
  add_library(cmn_daemon INTERFACE)
  target_link_libraries(cmn_daemon INTERFACE cmn_estimators cmn_hal)
endif()
