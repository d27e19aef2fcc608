file(GLOB CMN_MAP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmn-map/*.cpp)
if(CMN_MAP_SOURCES)
  add_executable(cmn-map ${CMN_MAP_SOURCES})
  target_link_libraries(cmn-map PRIVATE cmn_map_io_cv cmn_rgb_model opencv_imgcodecs opencv_highgui CLI11::CLI11 nlohmann_json::nlohmann_json cmn_warnings)
endif()

file(GLOB CMN_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmn-sim/*.cpp)
add_executable(cmn-sim ${CMN_SIM_SOURCES})
target_link_libraries(cmn-sim PRIVATE cmn_daemon cmn_hal cmn_map_io_cv CLI11::CLI11 nlohmann_json::nlohmann_json
                      Threads::Threads cmn_warnings)

# cmn-rt-jitter: wake-up latency of rt::PeriodicLoop on this machine (tools/jitter-bench compares
# it with cyclictest).
add_executable(cmn-rt-jitter ${CMAKE_CURRENT_SOURCE_DIR}/rt-jitter/main.cpp)
target_link_libraries(cmn-rt-jitter PRIVATE cmn_rt CLI11::CLI11 Threads::Threads cmn_warnings)

file(GLOB CMNCTL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmnctl/*.cpp)
add_executable(cmnctl ${CMNCTL_SOURCES})
target_link_libraries(cmnctl PRIVATE cmn_daemon cmn_map_io CLI11::CLI11 nlohmann_json::nlohmann_json cmn_warnings)

# cmn-hw: bring-up without cmnd (list, decode, live streams, emulators; docs/hardware.md). The
# subcommands live in cmn_hw_lib (one file per device, tested in tests/tools/cmn_hw_*_test.cpp);
# main.cpp only parses the command line.
file(GLOB CMN_HW_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmn-hw/*.cpp)
list(FILTER CMN_HW_LIB_SOURCES EXCLUDE REGEX ".*/main\\.cpp$")
if(CMN_HW_LIB_SOURCES)
  add_library(cmn_hw_lib STATIC ${CMN_HW_LIB_SOURCES})
  target_link_libraries(cmn_hw_lib PUBLIC cmn_daemon cmn_hal cmn_map_io nlohmann_json::nlohmann_json Threads::Threads
                        PRIVATE cmn_warnings)
else()
  add_library(cmn_hw_lib INTERFACE)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmn-hw/main.cpp)
  add_executable(cmn-hw ${CMAKE_CURRENT_SOURCE_DIR}/cmn-hw/main.cpp)
  target_link_libraries(cmn-hw PRIVATE cmn_hw_lib cmn_daemon CLI11::CLI11 cmn_warnings)
endif()
