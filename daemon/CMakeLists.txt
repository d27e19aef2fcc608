# cmn_daemon: cmnd's parts (config, worker, planning, status server, sd_notify); cmnd itself is
# daemon/cmnd_main.cpp.
file(GLOB_RECURSE CMN_DAEMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER CMN_DAEMON_SOURCES EXCLUDE REGEX "cmnd_main\\.cpp$")
add_library(cmn_daemon ${CMN_DAEMON_SOURCES})
target_link_libraries(cmn_daemon PUBLIC cmn_estimators cmn_rgb_model cmn_hal cmn_rt PRIVATE cmn_warnings)
# yaml-cpp: the config loader (daemon/config/); Threads: the watchdog supervisor (daemon/notify/).
target_link_libraries(cmn_daemon PRIVATE yaml-cpp PUBLIC Threads::Threads)
# status/snapshot_png.cpp draws with render_preview on OpenCV; goes when it draws on Canvas.
target_link_libraries(cmn_daemon PRIVATE cmn_map_io_cv)

# The status server: sd_listen_fds for socket activation, JSON lines on the socket.
pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
target_link_libraries(cmn_daemon PUBLIC nlohmann_json::nlohmann_json PRIVATE PkgConfig::LIBSYSTEMD)

# cmnd itself.
add_executable(cmnd ${CMAKE_CURRENT_SOURCE_DIR}/cmnd_main.cpp)
target_link_libraries(cmnd PRIVATE cmn_daemon cmn_map_io CLI11::CLI11 Threads::Threads cmn_warnings)
target_include_directories(cmnd PRIVATE ${PROJECT_SOURCE_DIR})
